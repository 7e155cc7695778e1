// `facestation speak`: a catalogue subject says typed text (the paper's speech extension). espeak-ng
// synthesises the
// audio and times the phonemes, the tables map them to visemes, the artificial set's visemes and eyes
// closed are transferred to the subject's neutral, and the speech timeline (coarticulation, a held
// expression from the subject's own matrices, blinks) drives the face: MP4 with the audio, .glb with
// morph-target animation (audio beside it), the timeline as JSON, or the WAV alone.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/processing/speech.h"
#include "facestation/processing/transfer.h"
#include "facestation/ui/cli_support.h"
#include "central_subject.h"
#include "facestation/faces/catalogue_faces.h"
#include "facestation/faces/face_export.h"
#include "facestation/faces/speech_face.h"
#include "facestation/faces/viseme_set.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/ict_landmarks.h"

namespace facestation::ui {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using faces::kVisemeSetName;

struct SpeakArgs {
    std::string data, subject, text, text_file, lang = "en", voice, expression, out, visemes = kVisemeSetName;
    double fps = 30.0;
    int rate = 160;
    unsigned blink_seed = 1;
    bool no_blinks = false, bare = false, json = false;
    CentralArgs central;
};

// The most text one `speak` takes, as the web API: a few minutes of speech. Longer text is refused before
// synthesis (whose memory grows with the text) rather than ending in an allocation failure.
constexpr std::size_t kMaxSpeechCharacters = 2000;

// Reads at most `limit` bytes and one more, so that a huge file or stream is never held whole.
std::string read_bounded(std::istream& in, std::size_t limit) {
    std::string text(limit + 1, '\0');
    in.read(text.data(), static_cast<std::streamsize>(text.size()));
    text.resize(static_cast<std::size_t>(in.gcount()));
    return text;
}

std::string checked_length(std::string text, const std::string& what) {
    // UTF-8 characters: every byte but continuation bytes (10xxxxxx) starts one.
    std::size_t chars = 0;
    for (const char c : text) chars += (static_cast<unsigned char>(c) & 0xC0) != 0x80;
    // A UTF-8 character has at most 4 bytes: more bytes than that cannot be within the limit.
    if (chars > kMaxSpeechCharacters || text.size() > 4 * kMaxSpeechCharacters)
        throw_error(ErrorCode::kInvalidArgument, what + " is too long (" + std::to_string(kMaxSpeechCharacters) + " characters at most)");
    return text;
}

std::string read_text(const SpeakArgs& a) {
    if (!a.text.empty() && !a.text_file.empty()) throw_error(ErrorCode::kInvalidArgument, "give --text or --text-file, not both");
    if (a.text == "-") return checked_length(read_bounded(std::cin, 4 * kMaxSpeechCharacters), "the text on standard input");
    if (!a.text_file.empty()) {
        std::ifstream in(a.text_file, std::ios::binary);
        if (!in) throw_error(ErrorCode::kNotFound, "cannot read --text-file " + a.text_file);
        return checked_length(read_bounded(in, 4 * kMaxSpeechCharacters), "--text-file " + a.text_file);
    }
    if (a.text.empty()) throw_error(ErrorCode::kInvalidArgument, "give the words: --text \"...\", --text-file FILE, or --text - for standard input");
    return checked_length(a.text, "--text");
}

// The station's own viseme set is built on first use (as `facestation visemes build` does, with its
// progress) rather than refused: it needs only the face model. A set named with --visemes that is not
// there is still an error.
void ensure_default_viseme_set(const fs::path& data_dir, const std::string& name, bool json) {
    if (name != kVisemeSetName) return;
    if (faces::open_catalogue_read_only(data_dir).registry().find_subject(name)) return;
    progress("no viseme set " + name + " in the catalogue yet: building it once (facestation visemes build)", json);
    storage::Catalogue catalogue(data_dir);
    const auto& ids = sim::ict_landmark_vertices();
    faces::build_and_store_viseme_set(catalogue, name, processing::default_face_model(), std::vector<int>(ids.begin(), ids.end()),
                                      faces::kVisemeHeadVertices, [&](const std::string& m) { progress(m, json); });
}

void run_speak(const SpeakArgs& a) {
    const auto start = std::chrono::steady_clock::now();
    // Every check comes before anything is written.
    const fs::path out(a.out);
    std::string kind = out.extension().string();
    if (!kind.empty()) kind.erase(0, 1);
    std::transform(kind.begin(), kind.end(), kind.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (kind != "mp4" && kind != "glb" && kind != "json" && kind != "wav")
        throw_error(ErrorCode::kInvalidArgument, "--out " + a.out + ": the file must end in .mp4, .glb, .json or .wav");
    faces::SpeechRequest request;
    request.subject = a.subject;
    request.lang = a.lang;
    request.fps = a.fps;  // checked (with the language) before the text is read from standard input
    const auto language = processing::parse_language(a.lang);
    if (!(a.fps > 0.0 && a.fps <= 120.0)) throw_error(ErrorCode::kInvalidArgument, "--fps must be in (0, 120]");
    request.text = read_text(a);
    (void)processing::parse_pose_weights(a.expression);
    request.voice = a.voice;
    request.expression = a.expression;
    request.visemes = a.visemes;
    request.rate = a.rate;
    request.blink_seed = a.blink_seed;
    request.blinks = !a.no_blinks;
    request.eyes_and_mouth = !a.bare;
    request.textured = kind == "mp4" || kind == "glb";
    ensure_default_viseme_set(data_dir_or_default(a.data), a.visemes, a.json);
    const auto catalogue = faces::open_catalogue_read_only(data_dir_or_default(a.data));  // the viseme set is the station's
    // A fleet subject from the centre (STATION/ID, or --central): its neutral (and matrices), textured
    // from the object store on a joined station.
    std::optional<faces::Face> central_face;
    if (const auto source = central_source(a.central, data_dir_or_default(a.data), a.subject)) {
        progress("fetching " + a.subject + " from the centre", a.json);
        central_face = load_central_face(*source, a.subject, !a.expression.empty(), request.textured, a.json);
        request.face = &*central_face;
    }
    faces::PreparedSpeech prepared = faces::prepare_speech(catalogue, request, [&](const std::string& m) { progress(m, a.json); });
    const auto& face = prepared.face;
    const auto& speech = prepared.speech;
    const auto& segments = prepared.segments;
    const auto& timeline = prepared.timeline;

    if (out.has_parent_path()) fs::create_directories(out.parent_path());
    progress("writing " + out.string() + " (" + std::to_string(timeline.weights.rows()) + " frames)", a.json);
    fs::path audio_file;
    if (kind == "json") {
        write_file_atomically(out, processing::speech_timeline_json(timeline, speech.phonemes));
    } else if (kind == "wav") {
        processing::write_wav(out, speech.sample_rate, speech.samples);
    } else if (kind == "mp4") {
        // The WAV goes to a temporary file beside the video for ffmpeg, removed afterwards.
        const fs::path tmp = out.parent_path() / ("." + out.filename().string() + "." + std::to_string(::getpid()) + ".wav");
        processing::write_wav(tmp, speech.sample_rate, speech.samples);
        try {
            prepared.animation.audio = tmp;
            faces::write_face(out, faces::OutputFormat::kMp4, face, prepared.animation);
        } catch (...) {
            std::error_code ec;
            fs::remove(tmp, ec);
            throw;
        }
        std::error_code ec;
        fs::remove(tmp, ec);
    } else {
        faces::write_face(out, faces::OutputFormat::kGlb, face, prepared.animation);
        // The audio beside it: glTF 2.0 has no audio; a player starts both together.
        audio_file = out;
        audio_file.replace_extension(".wav");
        try {
            processing::write_wav(audio_file, speech.sample_rate, speech.samples);
        } catch (...) {
            std::error_code ec;
            fs::remove(out, ec);
            throw;
        }
    }
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    int visemes_shown = 0;
    for (const auto& s : segments.segments) visemes_shown += s.viseme > 0;
    json r = {{"subject", face.subject.pseudonym},
              {"out", out.string()},
              {"format", kind},
              {"language", processing::language_code(language)},
              {"voice", speech.voice},
              {"duration_s", speech.duration_s()},
              {"sample_rate", speech.sample_rate},
              {"fps", a.fps},
              {"frames", timeline.weights.rows()},
              {"phonemes", speech.phonemes.size()},
              {"viseme_segments", visemes_shown},
              {"blinks", timeline.blinks.size()},
              {"unmapped_phonemes", segments.unmapped},
              {"elapsed_s", elapsed},
              {"real_time_factor", speech.duration_s() > 0 ? elapsed / speech.duration_s() : 0.0}};
    if (!audio_file.empty()) r["audio"] = audio_file.string();
    if (face.origin) r["fleet_origin"] = fleet_origin_json(*face.origin);
    if (a.json) std::cout << r.dump() << std::endl;
    else
        std::cout << "wrote " << out.string() << " (" << face.subject.pseudonym << " says " << speech.duration_s() << " s, "
                  << timeline.weights.rows() << " frames" << (audio_file.empty() ? "" : ", audio in " + audio_file.string()) << ")" << std::endl;
}

void add_speak_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<SpeakArgs>();
    auto* cmd = app.add_subcommand("speak",
                                   "A subject says typed text: espeak-ng speech, visemes from the artificial set transferred to the "
                                   "subject, coarticulation, an expression and blinks; .mp4 (H.264 + AAC), .glb (+ .wav beside it), "
                                   ".json timeline or .wav");
    add_data_option(*cmd, a->data);
    cmd->add_option("--subject", a->subject, "pseudonym or id, or STATION/ID of a fleet subject at the centre")->required();
    cmd->add_option("--text", a->text, "the words to say ('-': read them from standard input)");
    cmd->add_option("--text-file", a->text_file, "read the words from this UTF-8 file");
    cmd->add_option("--lang", a->lang, "en or pt")->capture_default_str();
    cmd->add_option("--voice", a->voice, "espeak-ng voice (default: en-us for en, pt-br for pt; e.g. en, pt)");
    cmd->add_option("--expression", a->expression, "expression held while speaking, from the subject's own poses: joy=0.4[,surprise=0.2]");
    cmd->add_option("--fps", a->fps, "frames per second")->capture_default_str();
    cmd->add_option("--rate", a->rate, "speech rate, words per minute (80..450)")->capture_default_str();
    cmd->add_option("--visemes", a->visemes, "the viseme set to use (facestation visemes list)")->capture_default_str();
    cmd->add_flag("--no-blinks", a->no_blinks, "no automatic blinks");
    cmd->add_flag("--bare", a->bare, "the face mesh alone: no eyeballs and inner mouth in the .glb and the video");
    cmd->add_option("--blink-seed", a->blink_seed, "seed of the blink times")->capture_default_str();
    cmd->add_option("--out", a->out, "output: talk.mp4, talk.glb (talk.wav beside it), talk.json or talk.wav")->required();
    add_central_options(cmd, a->central, "--subject");
    on_run(*cmd, a->json, "one JSON object describing what was written", exit_status, [a] { run_speak(*a); });
}
const bool kSpeakRegistered = register_command(add_speak_command);

}  // namespace
}  // namespace facestation::ui
