// A face speaking typed text (speech_face.h).
#include "facestation/faces/speech_face.h"

#include <algorithm>

#include "facestation/core/error.h"
#include "facestation/faces/catalogue_faces.h"
#include "facestation/processing/transfer.h"

namespace facestation::faces {

PreparedSpeech prepare_speech(const storage::Catalogue& catalogue, const SpeechRequest& r, const std::function<void(const std::string&)>& progress) {
    const auto say = [&](const std::string& m) {
        if (progress) progress(m);
    };
    if (!(r.fps > 0.0 && r.fps <= 120.0)) throw_error(ErrorCode::kInvalidArgument, "--fps must be in (0, 120]");
    const auto language = processing::parse_language(r.lang);
    if (r.text.find_first_not_of(" \t\r\n") == std::string::npos)
        throw_error(ErrorCode::kInvalidArgument, "the text to speak is empty");
    const auto expression = processing::parse_pose_weights(r.expression);

    say("loading " + r.subject);
    const auto subject = r.face ? r.face->subject : catalogue.registry().resolve_subject(r.subject);
    if (subject.kind == storage::SubjectKind::kArtificial)
        throw_error(ErrorCode::kInvalidArgument, "subject " + subject.pseudonym + " is an artificial viseme set, not a face to animate");
    PreparedSpeech p;
    // The subject's own matrices give the expression; without an expression its neutral is enough.
    if (r.face) {
        p.face = *r.face;
        if (!expression.empty() && p.face.basis.names.empty())
            throw_error(ErrorCode::kNotFound, "subject " + subject.pseudonym + " has no displacement matrices for --expression");
    } else {
        p.face = expression.empty() ? load_neutral(catalogue, subject.pseudonym, r.textured) : load_face(catalogue, subject, r.textured);
    }
    p.face.eyes_and_mouth = r.eyes_and_mouth;
    const Face visemes = load_viseme_set(catalogue, r.visemes);

    say("synthesising speech (" + std::string(processing::language_code(language)) + ")");
    processing::SpeechOptions so;
    so.language = language;
    so.voice = r.voice;
    so.words_per_minute = r.rate;
    p.speech = processing::synthesise_speech(r.text, so);
    p.segments = processing::viseme_segments(p.speech.phonemes, processing::phoneme_table(language, p.speech.voice), p.speech.duration_s(),
                                            processing::mouth_closing_s(p.speech));

    processing::SpeechTimelineOptions to;
    to.fps = r.fps;
    to.expression = expression;
    to.blinks = r.blinks;
    to.blink_seed = r.blink_seed;
    p.timeline = processing::speech_timeline(p.segments.segments, p.speech.duration_s(), to);

    // The basis the timeline drives: the transferred visemes and eyes closed, then the expression poses.
    const auto transferred = processing::transfer_poses(visemes.basis, p.face.mesh.V).target;
    auto& basis = p.animation.basis;
    basis.neutral = p.face.mesh.V;
    for (const auto& pose : p.timeline.poses) {
        const auto* from = &transferred;
        if (std::find(transferred.names.begin(), transferred.names.end(), pose) == transferred.names.end()) from = &p.face.basis;
        basis.names.push_back(pose);
        basis.displacements.push_back(from->displacements[static_cast<std::size_t>(processing::pose_index(*from, pose))]);
    }
    processing::validate_pose_basis(basis);
    p.animation.frames = FrameWeights{p.timeline.times_s, p.timeline.weights};
    p.animation.fps = r.fps;
    p.animation.name = "speech";
    return p;
}

}  // namespace facestation::faces
