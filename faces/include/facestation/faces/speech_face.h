// A face speaking typed text: the synthesised audio, its viseme segments, the timeline and the basis
// it drives (the artificial set's visemes transferred to the face, then the face's own expression
// poses), prepared once for every output (`facestation speak`, the web console's viewer).
#pragma once

#include <functional>
#include <string>

#include "facestation/faces/face.h"
#include "facestation/faces/face_export.h"
#include "facestation/faces/viseme_set.h"
#include "facestation/processing/speech.h"
#include "facestation/storage/catalogue.h"

namespace facestation::faces {

struct SpeechRequest {
    std::string subject;     // pseudonym or id
    std::string text;
    std::string lang = "en";
    std::string voice;       // empty: the language's default voice
    std::string expression;  // "joy=0.4,..." held while speaking; empty: none
    std::string visemes = kVisemeSetName;
    double fps = 30.0;
    int rate = 160;  // words per minute
    unsigned blink_seed = 1;
    bool blinks = true;
    bool textured = true;  // load the subject's texture (video and .glb)
    bool eyes_and_mouth = true;  // the face model's eyes and inner mouth with the face (false: the bare face)
    // The face already loaded (a fleet subject from the centre): used instead of looking `subject` up
    // in the catalogue; it needs its matrices when an expression is asked for.
    const Face* face = nullptr;
};

struct PreparedSpeech {
    Face face;
    processing::SynthesisedSpeech speech;
    processing::SegmentResult segments;
    processing::SpeechTimeline timeline;
    Animation animation;  // the timeline's poses (in its order) along its frames, named "speech"
};

// Checks the request (language, fps, text, expression, subject, viseme set) before any work, then
// synthesises and prepares. Throws Error(kInvalidArgument, kNotFound) with a one-line message.
PreparedSpeech prepare_speech(const storage::Catalogue& catalogue, const SpeechRequest& request,
                              const std::function<void(const std::string&)>& progress = {});

}  // namespace facestation::faces
