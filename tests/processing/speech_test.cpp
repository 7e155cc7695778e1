// Speech (speech.h, visemes.h): every phoneme the four voices emit is in a table; viseme onsets follow the
// engine's phoneme times within a frame; the artificial head really has its own topology and its
// transferred visemes close the lips for p/b/m and round them for o/u; 0 weight is the neutral exactly;
// and the animated mouth opening follows the audio's energy clearly better than a time-shifted baseline.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <set>

#include "animation_truth.h"
#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/speech.h"
#include "facestation/processing/transfer.h"
#include "facestation/processing/visemes.h"
#include "facestation/sim/ict_landmarks.h"
#include "test_data.h"

namespace facestation {
namespace {

using namespace processing;

// Sentences that between them use every English / Portuguese phoneme class (pangrams, minimal pairs,
// diphthongs, syllabic consonants, flaps, nasal vowels, both rhotics).
const std::vector<std::string> kEnglish = {
    "The quick brown fox jumps over the lazy dog.",
    "Pack my box with five dozen liquor jugs.",
    "She thought that the measure of a good choice was the joy it brought her father.",
    "Button, bottle, little rhythm: the water in the butter is better.",
    "Our hour of power: fire, hire, tower, flower, player, lawyer, buoy.",
    "Car park, bath, cloth, thought, north, force, cure, near, square, nurse, letter, happy, comma.",
    "Why would you measure the vision of a genre? Uh-oh, yes, no, maybe.",
    "I said hello to Ann and Ed, who went to the zoo in June with a huge unicorn.",
    "Strength, twelfth, sixths, anxious, rural, squirrel, mirror, world.",
};
const std::vector<std::string> kPortuguese = {
    "O rato roeu a roupa do rei de Roma.",
    "A vida é uma viagem, não um destino; o coração sabe o caminho.",
    "Três tigres tristes comeram trigo num trigal.",
    "Filho, olhe a janela: a chuva chega, e o vinho é bom.",
    "Eu quero pão, feijão, arroz e um mamão maduro amanhã de manhã.",
    "Ninguém sabe se o pai, a mãe ou o irmão foram à cidade.",
    "Ela disse que iria ao hospital às seis horas, depois do almoço.",
    "Quem canta seus males espanta; a gente vê o mar azul.",
};

const BaseFace& bf() { return base_face(); }
int lm(const char* name) { return *bf().index_of(name); }

// --------------------------------------------------------------------------- phonemes

TEST(SpeechPhonemes, EveryPhonemeOfEveryVoiceIsMapped) {
    struct Case {
        Language lang;
        const char* voice;
        const std::vector<std::string>* text;
    };
    for (const Case c : {Case{Language::kEnglish, "en-us", &kEnglish}, Case{Language::kEnglish, "en", &kEnglish},
                         Case{Language::kPortuguese, "pt-br", &kPortuguese}, Case{Language::kPortuguese, "pt", &kPortuguese}}) {
        std::set<std::string> seen, unmapped;
        const auto& table = phoneme_table(c.lang, c.voice);
        for (const auto& s : *c.text) {
            const auto speech = synthesise_speech(s, {c.lang, c.voice});
            ASSERT_GT(speech.phonemes.size(), 5u) << s;
            for (const auto& p : speech.phonemes) {
                seen.insert(p.phoneme);
                const bool ignored = std::find(table.ignored.begin(), table.ignored.end(), p.phoneme) != table.ignored.end();
                if (!ignored && !table.viseme.count(p.phoneme)) unmapped.insert(p.phoneme);
            }
            EXPECT_TRUE(viseme_segments(speech.phonemes, table, speech.duration_s()).unmapped.empty());
        }
        std::string all;
        for (const auto& p : seen) all += p + " ";
        std::printf("voice %s: %zu distinct phonemes: %s\n", c.voice, seen.size(), all.c_str());
        std::string bad;
        for (const auto& p : unmapped) bad += "'" + p + "' ";
        EXPECT_TRUE(unmapped.empty()) << c.voice << " emits unmapped phonemes: " << bad;
        // The corpus must exercise the table, or the test proves nothing.
        EXPECT_GE(seen.size(), c.lang == Language::kEnglish ? 40u : 30u) << c.voice;
    }
}

TEST(SpeechPhonemes, PortugueseUsesASubsetOfTheVisemes) {
    std::set<int> used;
    for (const auto& [p, v] : phoneme_table(Language::kPortuguese).viseme) used.insert(v);
    EXPECT_FALSE(used.count(3)) << "Portuguese has no dental fricatives (TH)";
    EXPECT_LT(used.size(), static_cast<std::size_t>(kVisemeCount));
    std::set<int> en;
    for (const auto& [p, v] : phoneme_table(Language::kEnglish).viseme) en.insert(v);
    EXPECT_EQ(en.size(), static_cast<std::size_t>(kVisemeCount)) << "English uses all 15 MPEG-4 visemes";
}

TEST(SpeechPhonemes, BadInputIsRefused) {
    EXPECT_THROW(synthesise_speech("   ", {}), Error);
    EXPECT_THROW(synthesise_speech("", {}), Error);
    EXPECT_THROW(synthesise_speech("hello", {Language::kEnglish, "no-such-voice"}), Error);
    EXPECT_THROW(parse_language("fr"), Error);
    EXPECT_THROW(parse_phoneme_table("15 p b\n", Language::kEnglish), Error);
    EXPECT_THROW(parse_phoneme_table("1 p b\n2 p\n", Language::kEnglish), Error);
    EXPECT_THROW(parse_phoneme_table("x p\n", Language::kEnglish), Error);
    EXPECT_EQ(parse_phoneme_table("# c\n1 p t#\n", Language::kEnglish).viseme.at("t#"), 1);
    EXPECT_THROW(parse_phoneme_table("10 aI\nsplit aI 99\n", Language::kEnglish), Error);
    // A diphthong shows its second element from halfway.
    const auto seg = viseme_segments({{"_", 0.0}, {"oU", 0.2}, {"_", 0.4}}, phoneme_table(Language::kEnglish), 0.6).segments;
    ASSERT_EQ(seg.size(), 4u);
    EXPECT_EQ(seg[1].viseme, 13);
    EXPECT_EQ(seg[2].viseme, 14);
    EXPECT_DOUBLE_EQ(seg[2].start_s, 0.3);
    // LETTER is an r-coloured vowel in en-us, a schwa in British en.
    EXPECT_EQ(phoneme_table(Language::kEnglish, "en-us").viseme.at("3"), 9);
    EXPECT_EQ(phoneme_table(Language::kEnglish, "en").viseme.at("3"), 11);
}

TEST(SpeechPhonemes, WavHeaderDescribesTheSamples) {
    const std::vector<std::int16_t> s = {0, 1, -1, 32767, -32768};
    const std::string b = wav_bytes(22050, s);
    ASSERT_EQ(b.size(), 44u + 10u);
    EXPECT_EQ(b.substr(0, 4), "RIFF");
    EXPECT_EQ(b.substr(8, 8), "WAVEfmt ");
    auto u32 = [&](std::size_t at) {
        return static_cast<std::uint32_t>(static_cast<unsigned char>(b[at])) | static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 1])) << 8 |
               static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 2])) << 16 |
               static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 3])) << 24;
    };
    EXPECT_EQ(u32(24), 22050u);
    EXPECT_EQ(u32(40), 10u);
    EXPECT_EQ(static_cast<unsigned char>(b[50]), 0xffu);  // 32767 little-endian
}

// --------------------------------------------------------------------------- timeline

// The displayed viseme (largest weight, silence when the visemes share less than half) at frame f.
int shown_viseme(const SpeechTimeline& tl, Eigen::Index f) {
    Eigen::Index best = 0;
    const double m = tl.weights.row(f).head(kVisemeCount - 1).maxCoeff(&best);
    const double silence = 1.0 - tl.weights.row(f).head(kVisemeCount - 1).sum();
    return m >= silence ? static_cast<int>(best) + 1 : 0;
}

TEST(SpeechTimelineTest, VisemeOnsetsFollowThePhonemeTimesWithinOneFrame) {
    int checked = 0, late = 0, swallowed = 0;
    double worst = 0.0;
    for (const auto lang : {Language::kEnglish, Language::kPortuguese}) {
        for (const auto& s : lang == Language::kEnglish ? kEnglish : kPortuguese) {
            const auto speech = synthesise_speech(s, {lang, ""});
            const auto seg = viseme_segments(speech.phonemes, phoneme_table(lang), speech.duration_s());
            SpeechTimelineOptions o;
            o.fps = 30.0;
            o.blinks = false;
            const auto tl = speech_timeline(seg.segments, speech.duration_s(), o);
            for (std::size_t i = 1; i < seg.segments.size(); ++i) {
                const auto& g = seg.segments[i];
                // Segments of three frames or more: shorter ones are swallowed by coarticulation by design.
                if (g.end_s - g.start_s < 3.0 / o.fps) continue;
                // A diphthong's second half starts at a derived time, not at an engine event.
                if (g.phonemes.substr(0, g.phonemes.find(' ')).find("(2)") != std::string::npos) continue;
                // Search from the previous segment's start; when the viseme already shows there, the short
                // segment between two of the same viseme was swallowed (coarticulation) and has no onset.
                const auto from = static_cast<Eigen::Index>(std::ceil(seg.segments[i - 1].start_s * o.fps - 1e-9));
                if (from < tl.weights.rows() && shown_viseme(tl, from) == g.viseme) {
                    ++swallowed;
                    continue;
                }
                Eigen::Index onset = -1;
                for (Eigen::Index f = from; f < tl.weights.rows() && tl.times_s[static_cast<std::size_t>(f)] <= g.end_s; ++f)
                    if (shown_viseme(tl, f) == g.viseme) {
                        onset = f;
                        break;
                    }
                ++checked;
                ASSERT_GE(onset, 0) << "viseme " << g.viseme << " (" << g.phonemes << ") never shows in '" << s << "'";
                const double err = std::abs(tl.times_s[static_cast<std::size_t>(onset)] - g.start_s);
                worst = std::max(worst, err);
                if (err > 1.0 / o.fps + 1e-9) ++late;
            }
        }
    }
    std::printf("viseme onsets: %d segments, worst |onset - phoneme time| %.1f ms (frame 33.3 ms), %d beyond a frame (%d skipped: already showing)\n",
                checked, worst * 1e3, late, swallowed);
    EXPECT_GT(checked, 100);
    EXPECT_EQ(late, 0);
}

// Speech ends with the mouth closed: the engine's last vowel used to stay open to the last frame (its
// sound fades out to the end of the audio); now the mouth closes where the voice stops, at the latest
// kMouthClosingS before the end.
TEST(SpeechTimelineTest, SpeechEndsWithTheMouthClosedInEitherLanguage) {
    int open_before = 0, sentences = 0;
    for (const auto lang : {Language::kEnglish, Language::kPortuguese}) {
        for (const auto& s : lang == Language::kEnglish ? kEnglish : kPortuguese) {
            const auto speech = synthesise_speech(s, {lang, ""});
            const double voiced = voiced_end_s(speech);
            ASSERT_GT(voiced, 0.0) << s;
            ASSERT_LE(voiced, speech.duration_s()) << s;
            SpeechTimelineOptions o;
            o.blinks = false;
            const auto mouth_at_end = [&](double voiced_end) {
                const auto seg = viseme_segments(speech.phonemes, phoneme_table(lang), speech.duration_s(), voiced_end);
                const auto tl = speech_timeline(seg.segments, speech.duration_s(), o);
                return tl.weights.row(tl.weights.rows() - 1).head(kVisemeCount - 1).sum();  // every viseme but silence
            };
            const double before = mouth_at_end(-1.0), after = mouth_at_end(mouth_closing_s(speech));
            std::printf("%-2s voiced until %.2f of %.2f s; last frame's mouth weight %.2f -> %.2f  '%s'\n",
                        std::string(language_code(lang)).c_str(), voiced, speech.duration_s(), before, after, s.c_str());
            open_before += before > 0.1 ? 1 : 0;
            ++sentences;
            EXPECT_LT(after, 0.05) << "'" << s << "' ends with an open mouth";
        }
    }
    EXPECT_GT(open_before, 0) << "without the closing, speech should still end open here (else the test shows nothing)";
    std::printf("%d of %d sentences ended open before\n", open_before, sentences);
    SynthesisedSpeech silent;
    silent.sample_rate = 22050;
    silent.samples.assign(22050, 0);
    EXPECT_EQ(voiced_end_s(silent), 0.0);
}

TEST(SpeechTimelineTest, LongSilenceIsExactlyNeutralAndWeightsStayInRange) {
    const std::vector<VisemeSegment> seg = {{0, 0.0, 1.0, "_"}, {10, 1.0, 1.3, "a"}, {0, 1.3, 2.5, "_"}};
    SpeechTimelineOptions o;
    o.blinks = false;
    const auto tl = speech_timeline(seg, 2.5, o);
    EXPECT_EQ(tl.weights.row(0).norm(), 0.0);                       // 1 s before speech: beyond the cutoff
    EXPECT_EQ(tl.weights.row(tl.weights.rows() - 1).norm(), 0.0);   // 1.2 s after it
    EXPECT_GT(tl.weights(36, tl.viseme_column(10)), 0.95);           // 1.2 s: inside the vowel
    EXPECT_GE(tl.weights.minCoeff(), 0.0);
    EXPECT_LE(tl.weights.maxCoeff(), 1.0 + 1e-12);
    // Expressions are held (eased in and out) and blinks appear at a human rate.
    o.blinks = true;
    o.expression = {{"joy", 0.4}};
    const auto tl2 = speech_timeline(seg, 60.0, o);
    EXPECT_NEAR(tl2.weights(900, kVisemeCount), 0.4, 1e-12);
    EXPECT_EQ(tl2.weights(0, kVisemeCount), 0.0);
    EXPECT_GE(tl2.blinks.size(), 12u);
    EXPECT_LE(tl2.blinks.size(), 40u);
    EXPECT_GT(tl2.weights.col(tl2.blink_column()).maxCoeff(), 0.99);
    o.expression = {{"viseme_aa", 0.4}};
    EXPECT_THROW(speech_timeline(seg, 2.5, o), Error);
    o.expression = {};
    o.fps = 0;
    EXPECT_THROW(speech_timeline(seg, 2.5, o), Error);
}

// --------------------------------------------------------------------------- the artificial head

struct Fixture {
    ArtificialHead head;
    VisemeSet set;
    testing::SimSubject subject;
    PoseBasis transferred;  // the visemes on the subject
};

const Fixture* fixture() {
    static const Fixture* f = [] {
        const auto& model = default_face_model();
        auto* x = new Fixture;
        const auto& ids = sim::ict_landmark_vertices();
        x->head = build_artificial_head(model, std::vector<int>(ids.begin(), ids.end()));
        x->set = correspond_artificial_head(x->head);
        x->subject = testing::make_subject(model, 11);
        x->transferred = transfer_poses(x->set.basis, x->subject.basis.neutral).target;
        return x;
    }();
    return f;
}

double gap(const Positions& V) { return (V.row(lm("lip_inner_upper_mid")) - V.row(lm("lip_inner_lower_mid"))).norm(); }
double width(const Positions& V) { return (V.row(lm("lip_inner_corner_l")) - V.row(lm("lip_inner_corner_r"))).norm(); }

TEST(ArtificialHead, HasItsOwnTopologyOfAboutSixThousandVertices) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& f = *fixture();
    EXPECT_NEAR(static_cast<double>(f.head.mesh.V.rows()), 6000.0, 60.0);
    EXPECT_EQ(f.head.landmark_vertex.size(), 48u);
    // Landmarks are exactly the known vertices.
    const auto& ids = sim::ict_landmark_vertices();
    for (int i = 0; i < 48; ++i)
        EXPECT_EQ(f.head.model_vertex[static_cast<std::size_t>(f.head.landmark_vertex[static_cast<std::size_t>(i)])], ids[static_cast<std::size_t>(i)]);
    EXPECT_NE(f.head.mesh.V.rows(), f.set.neutral.V.rows());
    EXPECT_EQ(f.set.neutral.V.rows(), 9648);
    EXPECT_EQ(f.set.basis.names.size(), 15u);  // 14 visemes + eyes closed
    std::printf("artificial head: %d vertices, %d triangles (face region of the model: %d vertices)\n", f.set.head_vertices,
                f.set.head_triangles, FaceModel::kFaceVertices.size());
}

TEST(ArtificialHead, TransferredVisemesCloseTheLipsForPbmAndRoundThemForOU) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& t = fixture()->transferred;
    const double n_gap = gap(t.neutral), n_width = width(t.neutral);
    const auto pose = [&](const char* v) { return interpolate(t, v, 1.0); };
    const double pp_gap = gap(pose("viseme_pp")), aa_gap = gap(pose("viseme_aa"));
    const double o_w = width(pose("viseme_o")), u_w = width(pose("viseme_u")), i_w = width(pose("viseme_i"));
    std::printf("inner lips on the subject (mm): neutral gap %.2f width %.2f | pp gap %.2f | aa gap %.2f | width o %.2f u %.2f i %.2f\n",
                n_gap, n_width, pp_gap, aa_gap, o_w, u_w, i_w);
    EXPECT_LT(pp_gap, 1.5) << "p/b/m must keep the lips closed";
    EXPECT_LT(pp_gap, n_gap + 0.5);
    EXPECT_GT(aa_gap, 8.0) << "aa opens the mouth";
    EXPECT_LT(o_w, n_width - 4.0) << "o is rounded";
    EXPECT_LT(u_w, n_width - 5.0) << "u is rounded";
    EXPECT_GT(i_w, u_w + 5.0) << "i is spread, u rounded";
    // Every viseme moves the mouth: none transfers as nothing.
    for (std::size_t k = 0; k < t.names.size(); ++k) EXPECT_GT(t.displacements[k].rowwise().norm().maxCoeff(), 1.0) << t.names[k];
}

TEST(ArtificialHead, ZeroWeightGivesTheNeutralExactly) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& t = fixture()->transferred;
    for (const auto& name : t.names) EXPECT_EQ((interpolate(t, name, 0.0) - t.neutral).cwiseAbs().maxCoeff(), 0.0) << name;
    const auto packed = pack_poses(t);
    Positions out;
    blend_into(packed, Eigen::VectorXd::Zero(static_cast<Eigen::Index>(t.names.size())), out);
    EXPECT_EQ((out - t.neutral).cwiseAbs().maxCoeff(), 0.0);
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
    const double n = static_cast<double>(a.size());
    const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n, mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
    double sab = 0, saa = 0, sbb = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        sab += (a[i] - ma) * (b[i] - mb);
        saa += (a[i] - ma) * (a[i] - ma);
        sbb += (b[i] - mb) * (b[i] - mb);
    }
    return sab / std::sqrt(saa * sbb);
}

TEST(ArtificialHead, MouthOpeningFollowsTheAudioEnergyBetterThanAShiftedBaseline) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& t = fixture()->transferred;
    const auto packed = pack_poses(t);
    std::mt19937 rng(5);
    double sum_r = 0, sum_base = 0;
    int n = 0;
    for (const auto lang : {Language::kEnglish, Language::kPortuguese}) {
        for (const auto& s : lang == Language::kEnglish ? kEnglish : kPortuguese) {
            const auto speech = synthesise_speech(s, {lang, ""});
            const auto seg = viseme_segments(speech.phonemes, phoneme_table(lang), speech.duration_s());
            SpeechTimelineOptions o;
            o.blinks = false;
            const auto tl = speech_timeline(seg.segments, speech.duration_s(), o);
            const auto cols = pose_indices(t, tl.poses);
            std::vector<double> opening, energy;
            Positions V;
            Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(t.names.size()));
            for (Eigen::Index f = 0; f < tl.weights.rows(); ++f) {
                for (std::size_t k = 0; k < cols.size(); ++k) w(cols[k]) = tl.weights(f, static_cast<Eigen::Index>(k));
                blend_into(packed, w, V);
                opening.push_back(gap(V));
                // RMS of the audio in the frame's window.
                const double t0 = (static_cast<double>(f) - 0.5) / o.fps, t1 = (static_cast<double>(f) + 0.5) / o.fps;
                const auto a = static_cast<std::size_t>(std::max(0.0, t0 * speech.sample_rate));
                const auto b = std::min(speech.samples.size(), static_cast<std::size_t>(std::max(0.0, t1 * speech.sample_rate)));
                double e = 0;
                for (std::size_t i = a; i < b; ++i) e += static_cast<double>(speech.samples[i]) * speech.samples[i];
                energy.push_back(b > a ? std::sqrt(e / static_cast<double>(b - a)) : 0.0);
            }
            const double r = pearson(opening, energy);
            // Baseline: the same opening curve shifted in time (circularly, by at least 0.5 s), which keeps
            // its statistics but breaks its alignment with the audio.
            double base = 0;
            const int shifts = 20;
            const auto len = static_cast<int>(opening.size());
            std::uniform_int_distribution<int> d(15, std::max(16, len - 15));
            for (int k = 0; k < shifts; ++k) {
                const int sh = d(rng);
                std::vector<double> shifted(opening.size());
                for (int i = 0; i < len; ++i) shifted[static_cast<std::size_t>((i + sh) % len)] = opening[static_cast<std::size_t>(i)];
                base += pearson(shifted, energy) / shifts;
            }
            sum_r += r;
            sum_base += base;
            ++n;
        }
    }
    const double mean_r = sum_r / n, mean_base = sum_base / n;
    std::printf("mouth opening vs audio RMS over %d sentences: Pearson r %.3f, time-shifted baseline %.3f\n", n, mean_r, mean_base);
    EXPECT_GT(mean_r, 0.35);
    EXPECT_GT(mean_r, mean_base + 0.25);
}

}  // namespace
}  // namespace facestation
