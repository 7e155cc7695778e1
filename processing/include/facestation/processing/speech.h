// Text to speech to visemes (the paper's speech extension): libespeak-ng synthesises the audio and reports
// every
// phoneme with its time in that audio (speak_lib.h phoneme events); the phoneme -> MPEG-4 viseme tables
// for English and Portuguese (processing/data/phonemes_{en,pt}.txt) turn them into viseme segments; and
// the speech timeline gives, per video frame, the weight of each viseme (Cohen-Massaro style dominance
// coarticulation), of a held expression and of automatic blinks.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "facestation/processing/animation.h"

namespace facestation::processing {

enum class Language { kEnglish, kPortuguese };

// "en" or "pt". Throws Error(kInvalidArgument) "unknown language 'x' (known: en, pt)".
Language parse_language(std::string_view code);
std::string_view language_code(Language language);
// The voice used when none is given: en-us for English (rhotic, matching the table), pt-br for Portuguese.
std::string_view default_voice(Language language);

// The 15 MPEG-4 visemes (MPEG-4 FBA), index = viseme number: sil, PP, FF, TH, DD, kk, CH, SS, nn, RR,
// aa, E, I, O, U (Oculus names, lower-cased).
inline constexpr int kVisemeCount = 15;
const std::array<std::string, kVisemeCount>& viseme_names();
// The pose name a viseme's displacement matrix is stored under: "viseme_pp" ... ("viseme_sil" for 0,
// which is the neutral and has no matrix).
std::string viseme_pose(int viseme);
// The eyes-closed pose of the artificial set, played as blinks.
inline constexpr std::string_view kBlinkPose = "eyes_closed";

struct PhonemeTable {
    Language language = Language::kEnglish;
    std::map<std::string, int, std::less<>> viseme;  // phoneme mnemonic -> viseme number
    std::vector<std::string> ignored;                 // marks that are not segments (';')
    std::map<std::string, int, std::less<>> second;   // diphthong -> viseme of its second half (MPEG-4
                                                      // visemes)
};
// The compiled-in table of a language (parsed once from its data file).
const PhonemeTable& phoneme_table(Language language);
// The table for a voice: as phoneme_table(), except that non-rhotic English voices (every en voice but
// en-us) show '3' (LETTER, a schwa there) as viseme 11 instead of 9 (MPEG-4 visemes).
const PhonemeTable& phoneme_table(Language language, std::string_view voice);
// Parses a table file: "# comment", "N phoneme ...", "ignore phoneme ...", "split phoneme N ..." (pairs:
// the diphthong shows viseme N over the second half of its duration). Throws Error(kInvalidArgument)
// naming the line for a viseme number outside 0..14, a phoneme listed twice or a malformed line.
PhonemeTable parse_phoneme_table(std::string_view text, Language language);

struct PhonemeEvent {
    std::string phoneme;  // eSpeak mnemonic as the event carries it
    double t_s = 0.0;     // start, seconds into the audio (the event's audio_position)
};

struct SpeechOptions {
    Language language = Language::kEnglish;
    std::string voice;       // empty: default_voice(language)
    int words_per_minute = 160;
};

struct SynthesisedSpeech {
    int sample_rate = 0;                  // Hz (22,050 for espeak-ng's voices)
    std::vector<std::int16_t> samples;    // mono PCM
    std::vector<PhonemeEvent> phonemes;   // in time order
    std::string voice;
    double duration_s() const { return sample_rate > 0 ? static_cast<double>(samples.size()) / sample_rate : 0.0; }
};

// Synthesises `text` (UTF-8). Serialised internally (the engine is one global instance). Throws
// Error(kInvalidArgument) for empty or blank text and for a voice espeak-ng does not know (naming it),
// Error(kNotFound) when the engine's data cannot be found, Error(kInternal) when synthesis fails.
SynthesisedSpeech synthesise_speech(std::string_view text, const SpeechOptions& options = {});

// Writes 16-bit mono PCM as a RIFF/WAVE file, atomically. Hand-written: the header is 44 fixed bytes and
// Debian's libsndfile would be a dependency for that alone.
void write_wav(const std::filesystem::path& path, int sample_rate, const std::vector<std::int16_t>& samples);
std::string wav_bytes(int sample_rate, const std::vector<std::int16_t>& samples);

// One phoneme (or a run of phonemes with the same viseme) on the timeline.
struct VisemeSegment {
    int viseme = 0;
    double start_s = 0.0, end_s = 0.0;
    std::string phonemes;  // the phonemes merged into it, space-separated
};

struct SegmentResult {
    std::vector<VisemeSegment> segments;    // covering [0, duration], consecutive same visemes merged
    std::vector<std::string> unmapped;      // phonemes the table does not know (each once); they hold the previous viseme
};
// Segments from the engine's events: each phoneme lasts until the next one starts (the last until
// `voiced_end_s`, then silence to `duration_s`; a negative voiced_end_s: the last until duration_s); a
// diphthong with a "split" entry shows its second element from halfway. Ignored marks are skipped.
SegmentResult viseme_segments(const std::vector<PhonemeEvent>& phonemes, const PhonemeTable& table, double duration_s,
                              double voiced_end_s = -1.0);

// Where the audio falls silent for good (s): the end of the last 10 ms window whose RMS is above
// `relative` of the loudest window's. The engine's last phoneme event comes before a trailing pause
// (long in Portuguese) that the mouth should close for. 0 for silent or empty audio.
double voiced_end_s(const SynthesisedSpeech& speech, double relative = 0.05);

// When the mouth starts to close, for viseme_segments' voiced_end_s: where the voice stops, and at the
// latest kMouthClosingS before the audio ends (the engine's final vowel fades out to the last sample, and
// speech must not end on an open mouth).
inline constexpr double kMouthClosingS = 0.15;
double mouth_closing_s(const SynthesisedSpeech& speech);

// Coarticulation in the manner of Cohen & Massaro (1993): every segment s has a dominance
//   D_s(t) = alpha_s                              inside the segment,
//   D_s(t) = min(alpha_s, alpha_c) * exp(-theta_s * d(t))   at distance d (s) outside it, 0 beyond the
//                                                          cutoff or where it falls under 1 % of alpha,
// with c the segment being spoken at t, and each viseme's weight is the dominance-weighted share of the
// segments showing it:
//   w_v(t) = sum_{s: viseme v} D_s(t) / sum_s D_s(t)    (silence segments pull towards the neutral).
// Two changes to the original (which measures from the segment's centre, uncapped): the distance from
// the segment's edges lets every segment reach its own target, and the cap keeps a strong segment
// (p b m must close the lips) from reaching into its neighbours more than they hold themselves, so the
// displayed viseme changes at the engine's phoneme time while neighbours still blend in (anticipation
// and carry-over). The price is a step in the weights where a strong segment ends. The cutoff makes the
// weights exactly 0 in a long silence, so the face is exactly the neutral there.
struct Dominance {
    double alpha = 1.0;   // strength
    double theta = 40.0;  // 1/s: how fast it falls off outside the segment
};
// Per viseme: bilabials and labiodentals dominate strongly (the lips must close or touch whatever the
// neighbours); rounded vowels spread far (anticipatory rounding); tongue-only consonants (t d k g n l)
// are weak, so their neighbours' lip shapes show through them.
const std::array<Dominance, kVisemeCount>& default_dominance();

struct Blink {
    double start_s = 0.0;
    double close_s = 0.1, hold_s = 0.05, open_s = 0.15;  // closing, fully closed, reopening
};
// Blink times for a clip of `duration_s`: intervals from a log-normal distribution with the mean of a
// speaking person's spontaneous blink rate (26 per minute in conversation, 17 at rest: Bentivoglio et al.,
// Mov. Disord. 12(6):1028-1034, 1997) and a coefficient of variation of 0.6 (blink intervals are
// long-tailed), no interval under 0.4 s; durations after the lid-movement figures of VanderWerf et al.,
// J. Neurophysiol. 89:2784-2796, 2003 (down phase faster than the up phase; a whole blink of about
// 300 ms). Both sets of figures are as recalled from those papers (not re-checked here; the
// speech-animation literature
// gives 15-20 per minute and 100-300 ms as estimates). Deterministic in `seed`.
std::vector<Blink> schedule_blinks(double duration_s, std::uint64_t seed, double blinks_per_minute = 26.0);
// The eyes-closed weight of a set of blinks at t (0 open .. 1 closed; eased closing and opening).
double blink_weight(const std::vector<Blink>& blinks, double t_s);

struct SpeechTimelineOptions {
    double fps = 30.0;
    PoseWeights expression;            // held while speaking ("joy" 0.4): eased in and out over ramp_s
    double expression_ramp_s = 0.3;
    bool blinks = true;
    std::uint64_t blink_seed = 1;
    double cutoff_s = 0.25;            // dominance is 0 this far outside a segment
    std::array<Dominance, kVisemeCount> dominance = default_dominance();
};

// Per frame (t = i / fps, i = 0 .. ceil(duration * fps)) the weight of every pose: the 14 viseme poses
// (viseme_pose(1..14)), kBlinkPose, then the expression poses in the order given.
struct SpeechTimeline {
    double fps = 30.0;
    double duration_s = 0.0;
    std::vector<std::string> poses;
    std::vector<double> times_s;
    Eigen::MatrixXd weights;  // #frames x #poses
    std::vector<VisemeSegment> segments;
    std::vector<Blink> blinks;
    int viseme_column(int viseme) const { return viseme - 1; }  // column of viseme 1..14
    int blink_column() const { return kVisemeCount - 1; }
};

// Throws Error(kInvalidArgument) for fps <= 0 or not finite, a negative duration, expression weights
// outside 0..1 or naming a viseme / the blink pose.
SpeechTimeline speech_timeline(const std::vector<VisemeSegment>& segments, double duration_s,
                               const SpeechTimelineOptions& options = {});
// The viseme weights alone at time t (what speech_timeline() samples), for tests and benchmarks.
Eigen::VectorXd viseme_weights_at(const std::vector<VisemeSegment>& segments, double t_s, const SpeechTimelineOptions& options);

// out = N + sum_k weights(k) M_k like blend_into(PackedPoses), reading only the poses whose weight is not
// 0: a speech frame has two or three visemes active of 15+ poses, so this streams a fifth of the bytes.
// All-zero weights give the neutral exactly.
void blend_active_into(const PackedPoses& poses, const Eigen::VectorXd& weights, Positions& out);

// JSON of the timeline: {"fps", "duration_s", "poses", "segments": [{"viseme", "name", "start_s",
// "end_s", "phonemes"}], "blinks": [...], "frames": [{"t", "visemes": {...}, "expression": {...},
// "blink"}]} (zero weights left out of "visemes").
std::string speech_timeline_json(const SpeechTimeline& timeline, const std::vector<PhonemeEvent>& phonemes);

}  // namespace facestation::processing
