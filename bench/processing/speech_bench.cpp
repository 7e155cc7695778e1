// Speech: for a 10-word sentence, the timeline plus every frame's geometry (target <= 5 ms;
// not the synthesis, not the rendering), beside the dense product over every pose and a naive baseline
// (a per-vertex loop over the double matrices for every frame); and the whole path to an MP4 (synthesis, transfer, timeline, rendering,
// H.264 + AAC) as a real-time factor (wall time / audio duration, one iteration). Inputs: the artificial
// viseme head (decimated face model, 14 visemes + eyes closed) transferred to a simulated person
// corresponded from the model's face area with its true landmarks.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>

#include "facestation/core/video_writer.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/mesh_render.h"
#include "facestation/processing/speech.h"
#include "facestation/processing/transfer.h"
#include "facestation/processing/visemes.h"
#include "facestation/sim/ict_landmarks.h"
#include "facestation/sim/person.h"

using namespace facestation;
using namespace facestation::processing;

namespace {

const char* kSentence = "The quick brown fox jumps over the lazy sleeping dog today.";  // 10 words

struct Inputs {
    Mesh topology;
    PoseBasis basis;  // 14 visemes + eyes closed on the person
    SynthesisedSpeech speech;
    std::vector<VisemeSegment> segments;
};

const Inputs& inputs() {
    static const Inputs in = [] {
        const FaceModel& model = default_face_model();
        const auto& ids = sim::ict_landmark_vertices();
        const auto head = build_artificial_head(model, std::vector<int>(ids.begin(), ids.end()));
        const auto set = correspond_artificial_head(head);
        Eigen::Index n = 0;
        while (n < model.triangles.rows() && model.triangle_polygon[static_cast<std::size_t>(n)] < FaceModel::kFacePolygons.end) ++n;
        const sim::Person person = sim::make_person(model, 77);
        const Positions all = sim::person_vertices(model, person, Eigen::VectorXd());
        Mesh face;
        face.V = all.topRows(FaceModel::kFaceVertices.end);
        face.F = model.triangles.topRows(n);
        Inputs out;
        out.topology = correspond(face, sim::true_landmarks(all)).mesh;
        out.basis = transfer_poses(set.basis, out.topology.V).target;
        out.speech = synthesise_speech(kSentence, {});
        out.segments = viseme_segments(out.speech.phonemes, phoneme_table(Language::kEnglish), out.speech.duration_s()).segments;
        return out;
    }();
    return in;
}

// The timeline's columns as basis indices (the basis is in the timeline's pose order but for the
// expression columns, which this sentence has none of).
std::vector<int> columns(const PoseBasis& b, const SpeechTimeline& tl) { return pose_indices(b, tl.poses); }

void BM_SpeechTimelineAndGeometry(benchmark::State& state) {
    const Inputs& in = inputs();
    const PackedPoses packed = pack_poses(in.basis);
    Positions V;
    Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(in.basis.names.size()));
    Eigen::Index frames = 0;
    for (auto _ : state) {
        const auto tl = speech_timeline(in.segments, in.speech.duration_s());
        const auto cols = columns(in.basis, tl);
        for (Eigen::Index f = 0; f < tl.weights.rows(); ++f) {
            for (std::size_t k = 0; k < cols.size(); ++k) w(cols[k]) = tl.weights(f, static_cast<Eigen::Index>(k));
            blend_active_into(packed, w, V);
            benchmark::DoNotOptimize(V.data());
        }
        frames = tl.weights.rows();
    }
    state.counters["frames"] = static_cast<double>(frames);
    state.counters["audio_s"] = in.speech.duration_s();
}
BENCHMARK(BM_SpeechTimelineAndGeometry)->Unit(benchmark::kMillisecond);

// The same with the dense product over every pose (blend_into), to show what skipping zeros buys.
void BM_SpeechTimelineAndGeometryDense(benchmark::State& state) {
    const Inputs& in = inputs();
    const PackedPoses packed = pack_poses(in.basis);
    Positions V;
    Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(in.basis.names.size()));
    for (auto _ : state) {
        const auto tl = speech_timeline(in.segments, in.speech.duration_s());
        const auto cols = columns(in.basis, tl);
        for (Eigen::Index f = 0; f < tl.weights.rows(); ++f) {
            for (std::size_t k = 0; k < cols.size(); ++k) w(cols[k]) = tl.weights(f, static_cast<Eigen::Index>(k));
            blend_into(packed, w, V);
            benchmark::DoNotOptimize(V.data());
        }
    }
}
BENCHMARK(BM_SpeechTimelineAndGeometryDense)->Unit(benchmark::kMillisecond);

void BM_SpeechTimelineAndGeometryNaive(benchmark::State& state) {
    const Inputs& in = inputs();
    Positions V(in.basis.neutral.rows(), 3);
    for (auto _ : state) {
        const auto tl = speech_timeline(in.segments, in.speech.duration_s());
        const auto cols = columns(in.basis, tl);
        for (Eigen::Index f = 0; f < tl.weights.rows(); ++f) {
            for (Eigen::Index i = 0; i < V.rows(); ++i)
                for (int c = 0; c < 3; ++c) {
                    double x = in.basis.neutral(i, c);
                    for (std::size_t k = 0; k < cols.size(); ++k)
                        x += tl.weights(f, static_cast<Eigen::Index>(k)) * in.basis.displacements[static_cast<std::size_t>(cols[k])](i, c);
                    V(i, c) = x;
                }
            benchmark::DoNotOptimize(V.data());
        }
    }
}
BENCHMARK(BM_SpeechTimelineAndGeometryNaive)->Unit(benchmark::kMillisecond);

// The timeline alone (coarticulation and blinks at 30 fps).
void BM_SpeechTimelineOnly(benchmark::State& state) {
    const Inputs& in = inputs();
    for (auto _ : state) benchmark::DoNotOptimize(speech_timeline(in.segments, in.speech.duration_s()).weights.data());
}
BENCHMARK(BM_SpeechTimelineOnly)->Unit(benchmark::kMicrosecond);

// Text to MP4 as `facestation speak` does it after loading the catalogue: synthesis, transfer, timeline,
// rendering at 640 x 480 and H.264 + AAC through ffmpeg. Wall time.
void BM_SpeakToMp4(benchmark::State& state) {
    const Inputs& in = inputs();
    const FaceModel& model = default_face_model();
    const auto& ids = sim::ict_landmark_vertices();
    static const VisemeSet set = correspond_artificial_head(build_artificial_head(model, std::vector<int>(ids.begin(), ids.end())));
    const auto dir = std::filesystem::temp_directory_path();
    const auto wav = dir / ("facestation-bench-" + std::to_string(::getpid()) + ".wav");
    const auto mp4 = dir / ("facestation-bench-" + std::to_string(::getpid()) + ".mp4");
    double rtf = 0.0;
    for (auto _ : state) {
        const auto t0 = std::chrono::steady_clock::now();
        const auto speech = synthesise_speech(kSentence, {});
        const auto seg = viseme_segments(speech.phonemes, phoneme_table(Language::kEnglish), speech.duration_s()).segments;
        const auto basis = transfer_poses(set.basis, in.topology.V).target;
        const auto tl = speech_timeline(seg, speech.duration_s());
        const auto cols = columns(basis, tl);
        const PackedPoses packed = pack_poses(basis);
        write_wav(wav, speech.sample_rate, speech.samples);
        VideoOptions vo;
        vo.preset = "veryfast";
        vo.audio = wav;
        VideoWriter writer(mp4, 640, 480, vo);
        Eigen::AlignedBox3d box;
        for (Eigen::Index i = 0; i < basis.neutral.rows(); ++i) box.extend(basis.neutral.row(i).transpose());
        Positions V;
        Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(basis.names.size()));
        for (Eigen::Index f = 0; f < tl.weights.rows(); ++f) {
            for (std::size_t k = 0; k < cols.size(); ++k) w(cols[k]) = tl.weights(f, static_cast<Eigen::Index>(k));
            blend_active_into(packed, w, V);
            Mesh m;
            m.V = V;
            m.F = in.topology.F;
            RenderOptions ro;
            ro.framing = box;
            writer.write(render_mesh(m, ro));
        }
        writer.finish();
        rtf = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / speech.duration_s();
    }
    std::error_code ec;
    std::filesystem::remove(wav, ec);
    std::filesystem::remove(mp4, ec);
    state.counters["real_time_factor"] = rtf;
}
BENCHMARK(BM_SpeakToMp4)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

}  // namespace
