// libespeak-ng through its speak_lib.h interface: synchronous synthesis into memory with phoneme events
// (espeakINITIALIZE_PHONEME_EVENTS), the only interface that reports each phoneme with its audio position
// (espeak-ng's speak_lib.h). Also the WAV writer.
#include <espeak-ng/speak_lib.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <mutex>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/processing/speech.h"

namespace facestation::processing {

namespace {

// The engine is one process-wide instance with global state: every use is serialised on this mutex,
// and it is initialised once.
std::mutex& engine_mutex() {
    static std::mutex m;
    return m;
}

struct Collector {
    std::vector<std::int16_t>* samples = nullptr;
    std::vector<PhonemeEvent>* phonemes = nullptr;
};

int synth_callback(short* wav, int numsamples, espeak_EVENT* events) {
    Collector* c = nullptr;
    for (espeak_EVENT* e = events; e && e->type != espeakEVENT_LIST_TERMINATED; ++e) {
        c = static_cast<Collector*>(e->user_data);
        if (!c) continue;
        if (e->type == espeakEVENT_PHONEME) {
            // id.string holds up to 8 bytes, zero-terminated only when shorter.
            const std::size_t n = strnlen(e->id.string, sizeof e->id.string);
            c->phonemes->push_back({std::string(e->id.string, n), e->audio_position / 1000.0});
        }
    }
    if (!c && events) c = static_cast<Collector*>(events->user_data);
    if (c && wav && numsamples > 0) c->samples->insert(c->samples->end(), wav, wav + numsamples);
    return 0;
}

int initialise_engine() {
    static int rate = [] {
        const int r = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr, espeakINITIALIZE_PHONEME_EVENTS);
        if (r <= 0) return r;
        espeak_SetSynthCallback(synth_callback);
        return r;
    }();
    if (rate <= 0)
        throw_error(ErrorCode::kNotFound,
                    "espeak-ng could not start (its voice data was not found): install the Debian packages espeak-ng and "
                    "libespeak-ng-dev (scripts/setup does)");
    return rate;
}

}  // namespace

SynthesisedSpeech synthesise_speech(std::string_view text, const SpeechOptions& options) {
    if (std::all_of(text.begin(), text.end(), [](unsigned char ch) { return std::isspace(ch); }))
        throw_error(ErrorCode::kInvalidArgument, "the text is empty: give some words to say");
    const std::string voice = options.voice.empty() ? std::string(default_voice(options.language)) : options.voice;
    if (options.words_per_minute < 80 || options.words_per_minute > 450)
        throw_error(ErrorCode::kInvalidArgument, "speech rate " + std::to_string(options.words_per_minute) + " words/min is outside 80..450");

    std::lock_guard lock(engine_mutex());
    SynthesisedSpeech out;
    out.sample_rate = initialise_engine();
    out.voice = voice;
    if (espeak_SetVoiceByName(voice.c_str()) != EE_OK)
        throw_error(ErrorCode::kInvalidArgument, "unknown voice '" + voice + "' (espeak-ng --voices lists them; e.g. en, en-us, pt, pt-br)");
    espeak_SetParameter(espeakRATE, options.words_per_minute, 0);
    Collector c{&out.samples, &out.phonemes};
    const std::string z(text);
    const espeak_ERROR err = espeak_Synth(z.c_str(), z.size() + 1, 0, POS_CHARACTER, 0, espeakCHARS_UTF8, nullptr, &c);
    if (err != EE_OK || espeak_Synchronize() != EE_OK)
        throw_error(ErrorCode::kInternal, "espeak-ng failed to synthesise the text (error " + std::to_string(static_cast<int>(err)) + ")");
    std::stable_sort(out.phonemes.begin(), out.phonemes.end(), [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
    if (out.samples.empty()) throw_error(ErrorCode::kInvalidArgument, "the text gives no speech (nothing to say in it)");
    return out;
}

std::string wav_bytes(int sample_rate, const std::vector<std::int16_t>& samples) {
    if (sample_rate <= 0) throw_error(ErrorCode::kInvalidArgument, "WAV sample rate must be positive");
    std::string b;
    const auto u32 = [&](std::uint32_t v) { for (int i = 0; i < 4; ++i) b.push_back(static_cast<char>((v >> (8 * i)) & 0xff)); };
    const auto u16 = [&](std::uint16_t v) { for (int i = 0; i < 2; ++i) b.push_back(static_cast<char>((v >> (8 * i)) & 0xff)); };
    const auto data_bytes = static_cast<std::uint32_t>(samples.size() * 2);
    b += "RIFF";
    u32(36 + data_bytes);
    b += "WAVEfmt ";
    u32(16);
    u16(1);  // PCM
    u16(1);  // mono
    u32(static_cast<std::uint32_t>(sample_rate));
    u32(static_cast<std::uint32_t>(sample_rate) * 2);
    u16(2);
    u16(16);
    b += "data";
    u32(data_bytes);
    for (const std::int16_t s : samples) u16(static_cast<std::uint16_t>(s));
    return b;
}

void write_wav(const std::filesystem::path& path, int sample_rate, const std::vector<std::int16_t>& samples) {
    write_file_atomically(path, wav_bytes(sample_rate, samples));
}

}  // namespace facestation::processing
