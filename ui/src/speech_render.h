// Internal to ui/: a catalogue subject's speech prepared once for every output, shared by `facestation
// speak` (speak_command.cpp) and the operator console's viewer (ui/server): the synthesised audio, the
// viseme segments, the timeline and the basis it drives (the artificial set's visemes transferred to the
// subject, then the subject's own expression poses).
#pragma once

#include <string>

#include "animation_io.h"
#include "facestation/processing/speech.h"
#include "facestation/storage/catalogue.h"
#include "viseme_store.h"

namespace facestation::ui {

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
    // The subject already loaded (a fleet subject from the centre, central_subject.h): used instead of
    // looking `subject` up in the catalogue; it needs its matrices when an expression is asked for.
    const SubjectFace* face = nullptr;
};

struct PreparedSpeech {
    SubjectFace face;
    processing::SynthesisedSpeech speech;
    processing::SegmentResult segments;
    processing::SpeechTimeline timeline;
    processing::PoseBasis basis;  // the timeline's poses, in its order
    FrameWeights frames;
};

// Checks the request (language, fps, text, expression, subject, viseme set) before any work, then
// synthesises and prepares. Throws Error(kInvalidArgument, kNotFound) with a one-line message.
PreparedSpeech prepare_speech(const storage::Catalogue& catalogue, const SpeechRequest& request, bool quiet);

// The .glb of the prepared speech: the face with one morph target per pose and the speech animation.
processing::GltfFace speech_gltf(const PreparedSpeech& prepared);

}  // namespace facestation::ui
