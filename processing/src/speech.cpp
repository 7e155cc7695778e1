// Phoneme tables, viseme segments, dominance coarticulation, blinks and the speech timeline (speech.h).
#include "facestation/processing/speech.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "facestation/core/error.h"
#include "speech_data.h"

namespace facestation::processing {

Language parse_language(std::string_view code) {
    if (code == "en") return Language::kEnglish;
    if (code == "pt") return Language::kPortuguese;
    throw_error(ErrorCode::kInvalidArgument, "unknown language '" + std::string(code) + "' (known: en, pt)");
}

std::string_view language_code(Language language) { return language == Language::kEnglish ? "en" : "pt"; }

std::string_view default_voice(Language language) { return language == Language::kEnglish ? "en-us" : "pt-br"; }

const std::array<std::string, kVisemeCount>& viseme_names() {
    static const std::array<std::string, kVisemeCount> names = {"sil", "pp", "ff", "th", "dd", "kk", "ch", "ss",
                                                                "nn",  "rr", "aa", "e",  "i",  "o",  "u"};
    return names;
}

std::string viseme_pose(int viseme) {
    if (viseme < 0 || viseme >= kVisemeCount) throw_error(ErrorCode::kInvalidArgument, "viseme " + std::to_string(viseme) + " is outside 0..14");
    return "viseme_" + viseme_names()[static_cast<std::size_t>(viseme)];
}

PhonemeTable parse_phoneme_table(std::string_view text, Language language) {
    PhonemeTable t;
    t.language = language;
    std::istringstream in{std::string(text)};
    std::string line;
    int n = 0;
    while (std::getline(in, line)) {
        ++n;
        const auto hash = line.find('#');
        // '#' starts a comment only at the line's start or after a space: t# and s# are phonemes.
        if (hash == 0) continue;
        std::istringstream ls(line);
        std::string head;
        if (!(ls >> head)) continue;
        const auto where = "phoneme table " + std::string(language_code(language)) + " line " + std::to_string(n);
        std::string p;
        if (head == "ignore") {
            while (ls >> p) t.ignored.push_back(p);
            continue;
        }
        if (head == "split") {
            int v2 = -1;
            while (ls >> p) {
                if (!(ls >> v2) || v2 < 0 || v2 >= kVisemeCount)
                    throw_error(ErrorCode::kInvalidArgument, where + ": split " + p + " needs a viseme number 0..14");
                if (!t.second.emplace(p, v2).second) throw_error(ErrorCode::kInvalidArgument, where + ": split '" + p + "' listed twice");
            }
            continue;
        }
        int v = -1;
        try {
            std::size_t used = 0;
            v = std::stoi(head, &used);
            if (used != head.size()) v = -1;
        } catch (const std::exception&) {
            v = -1;
        }
        if (v < 0 || v >= kVisemeCount) throw_error(ErrorCode::kInvalidArgument, where + ": '" + head + "' is not a viseme number 0..14");
        while (ls >> p)
            if (!t.viseme.emplace(p, v).second) throw_error(ErrorCode::kInvalidArgument, where + ": phoneme '" + p + "' listed twice");
    }
    if (t.viseme.empty()) throw_error(ErrorCode::kInvalidArgument, "phoneme table " + std::string(language_code(language)) + " is empty");
    return t;
}

const PhonemeTable& phoneme_table(Language language) {
    static const PhonemeTable en = parse_phoneme_table(detail::kPhonemesEn, Language::kEnglish);
    static const PhonemeTable pt = parse_phoneme_table(detail::kPhonemesPt, Language::kPortuguese);
    return language == Language::kEnglish ? en : pt;
}

const PhonemeTable& phoneme_table(Language language, std::string_view voice) {
    static const PhonemeTable non_rhotic = [] {
        PhonemeTable t = phoneme_table(Language::kEnglish);
        t.viseme["3"] = 11;
        return t;
    }();
    const bool rhotic = voice.empty() || voice == "en-us" || voice.rfind("en-us", 0) == 0;
    if (language == Language::kEnglish && !rhotic && voice.rfind("en", 0) == 0) return non_rhotic;
    return phoneme_table(language);
}

double voiced_end_s(const SynthesisedSpeech& speech, double relative) {
    if (speech.sample_rate <= 0 || speech.samples.empty()) return 0.0;
    const std::size_t window = std::max<std::size_t>(1, static_cast<std::size_t>(speech.sample_rate) / 100);
    std::vector<double> rms;
    for (std::size_t i = 0; i < speech.samples.size(); i += window) {
        double sum = 0.0;
        const std::size_t end = std::min(speech.samples.size(), i + window);
        for (std::size_t j = i; j < end; ++j) sum += static_cast<double>(speech.samples[j]) * speech.samples[j];
        rms.push_back(std::sqrt(sum / static_cast<double>(end - i)));
    }
    const double loudest = *std::max_element(rms.begin(), rms.end());
    if (!(loudest > 0.0)) return 0.0;
    for (std::size_t w = rms.size(); w-- > 0;)
        if (rms[w] > relative * loudest)
            return std::min(speech.duration_s(), static_cast<double>((w + 1) * window) / speech.sample_rate);
    return 0.0;
}

double mouth_closing_s(const SynthesisedSpeech& speech) {
    return std::max(0.0, std::min(voiced_end_s(speech), speech.duration_s() - kMouthClosingS));
}

SegmentResult viseme_segments(const std::vector<PhonemeEvent>& phonemes, const PhonemeTable& table, double duration_s,
                              double voiced_end_s) {
    SegmentResult r;
    std::set<std::string> unmapped;
    struct Mapped {
        int viseme;
        double t;
        std::string phoneme;
    };
    std::vector<Mapped> m;
    int previous = 0;
    for (const auto& e : phonemes) {
        if (std::find(table.ignored.begin(), table.ignored.end(), e.phoneme) != table.ignored.end()) continue;
        const auto it = table.viseme.find(e.phoneme);
        int v = previous;
        if (it == table.viseme.end()) unmapped.insert(e.phoneme);
        else v = it->second;
        m.push_back({v, std::clamp(e.t_s, 0.0, duration_s), e.phoneme});
        if (const auto s2 = table.second.find(e.phoneme); s2 != table.second.end()) m.push_back({s2->second, -1.0, e.phoneme + "(2)"});
        previous = m.back().viseme;
    }
    // A diphthong's second half starts midway to the next phoneme (or to the end of the audio).
    for (std::size_t i = 0; i < m.size(); ++i)
        if (m[i].t < 0.0) {
            const double next = i + 1 < m.size() ? m[i + 1].t : duration_s;
            m[i].t = 0.5 * (m[i - 1].t + std::max(next, m[i - 1].t));
        }
    // Silence from the start of the audio to the first phoneme, and from where the voice stops (after
    // the last phoneme has begun) to the end.
    if (m.empty() || m.front().t > 0.0) m.insert(m.begin(), {0, 0.0, "_"});
    // The engine's closing pause event may come at the very end (or not at all): events from the
    // closing on are dropped (a final phoneme begun in the fade is not shown) and silence follows.
    if (voiced_end_s > 0.0 && voiced_end_s < duration_s - 1e-3) {
        while (m.size() > 1 && m.back().t >= voiced_end_s) m.pop_back();
        if (m.back().viseme != 0) m.push_back({0, voiced_end_s, "_"});
    }
    for (std::size_t i = 0; i < m.size(); ++i) {
        const double end = i + 1 < m.size() ? m[i + 1].t : duration_s;
        if (!r.segments.empty() && r.segments.back().viseme == m[i].viseme) {
            r.segments.back().end_s = std::max(r.segments.back().end_s, end);
            r.segments.back().phonemes += " " + m[i].phoneme;
            continue;
        }
        if (end <= m[i].t && i + 1 < m.size()) continue;  // zero-length event (two at the same time): the later wins
        r.segments.push_back({m[i].viseme, m[i].t, std::max(end, m[i].t), m[i].phoneme});
    }
    r.unmapped.assign(unmapped.begin(), unmapped.end());
    return r;
}

const std::array<Dominance, kVisemeCount>& default_dominance() {
    // alpha: strength against the neighbours; theta (1/s): fall-off outside the segment. At theta = 40/s
    // a neighbour's pull halves every 17 ms, so a segment of one frame (33 ms) or more shows its own
    // shape; rounding (o, u, r, ch) falls off at 25/s and reaches ~100 ms into its neighbours.
    static const std::array<Dominance, kVisemeCount> d = {{
        {1.0, 40.0},  // sil
        {4.0, 40.0},  // pp: lips must close
        {3.0, 40.0},  // ff: lower lip to teeth
        {1.0, 40.0},  // th
        {0.5, 50.0},  // dd: tongue only
        {0.5, 50.0},  // kk: tongue only
        {1.2, 25.0},  // ch: protruded
        {1.0, 40.0},  // ss
        {0.5, 50.0},  // nn: tongue only
        {1.2, 25.0},  // rr: rounded
        {1.0, 40.0},  // aa
        {1.0, 40.0},  // e
        {1.0, 40.0},  // i
        {1.2, 25.0},  // o: anticipatory rounding
        {1.2, 25.0},  // u: anticipatory rounding
    }};
    return d;
}

namespace {

double dominance_at(const VisemeSegment& s, const Dominance& d, double t, double cutoff, double cap) {
    const double dist = t < s.start_s ? s.start_s - t : (t > s.end_s ? t - s.end_s : 0.0);
    // Beyond where it has fallen to 1 % (ln 100 / theta) a segment no longer shows: exactly 0 from there,
    // so a frame blends only the two or three segments around it.
    if (dist > std::min(cutoff, 4.605 / d.theta)) return 0.0;
    if (dist == 0.0) return d.alpha;
    return std::min(d.alpha, cap) * std::exp(-d.theta * dist);
}

// The viseme weights at t into w (size kVisemeCount - 1, index viseme - 1), scanning only segments that
// can reach t (segments are sorted; `first` is advanced monotonically by the caller).
void weights_into(const std::vector<VisemeSegment>& segments, std::size_t& first, double t, const SpeechTimelineOptions& o,
                  double* w) {
    std::fill(w, w + kVisemeCount - 1, 0.0);
    while (first < segments.size() && segments[first].end_s + o.cutoff_s < t) ++first;
    // The strength of the segment being spoken at t caps every other segment's reach into it.
    double cap = 1.0;
    for (std::size_t i = first; i < segments.size() && segments[i].start_s <= t; ++i)
        if (t < segments[i].end_s || i + 1 == segments.size()) cap = o.dominance[static_cast<std::size_t>(segments[i].viseme)].alpha;
    double total = 0.0;
    for (std::size_t i = first; i < segments.size() && segments[i].start_s - o.cutoff_s <= t; ++i) {
        const auto& s = segments[i];
        const double D = dominance_at(s, o.dominance[static_cast<std::size_t>(s.viseme)], t, o.cutoff_s, cap);
        total += D;
        if (s.viseme > 0) w[s.viseme - 1] += D;
    }
    if (total > 0.0)
        for (int k = 0; k < kVisemeCount - 1; ++k) w[k] /= total;
}

double smoothstep(double x) {
    x = std::clamp(x, 0.0, 1.0);
    return x * x * (3.0 - 2.0 * x);
}

}  // namespace

Eigen::VectorXd viseme_weights_at(const std::vector<VisemeSegment>& segments, double t_s, const SpeechTimelineOptions& options) {
    Eigen::VectorXd w(kVisemeCount - 1);
    std::size_t first = 0;
    weights_into(segments, first, t_s, options, w.data());
    return w;
}

std::vector<Blink> schedule_blinks(double duration_s, std::uint64_t seed, double blinks_per_minute) {
    std::vector<Blink> out;
    if (!(duration_s > 0.0) || !(blinks_per_minute > 0.0)) return out;
    std::mt19937_64 rng(seed);
    const double mean = 60.0 / blinks_per_minute, cv = 0.6;
    // Log-normal with that mean and coefficient of variation.
    const double sigma2 = std::log(1.0 + cv * cv), mu = std::log(mean) - 0.5 * sigma2;
    std::lognormal_distribution<double> interval(mu, std::sqrt(sigma2));
    std::uniform_real_distribution<double> jitter(0.9, 1.1);
    // The first blink comes within the first interval, not at t = 0 (a clip starting on a blink looks wrong).
    double t = std::uniform_real_distribution<double>(0.3, std::max(0.31, mean))(rng);
    while (true) {
        Blink b;
        b.start_s = t;
        b.close_s *= jitter(rng);
        b.open_s *= jitter(rng);
        if (b.start_s + b.close_s + b.hold_s + b.open_s > duration_s) break;
        out.push_back(b);
        t += std::max(0.4, interval(rng)) + b.close_s + b.hold_s + b.open_s;
    }
    return out;
}

double blink_weight(const std::vector<Blink>& blinks, double t) {
    double w = 0.0;
    for (const auto& b : blinks) {
        const double u = t - b.start_s;
        if (u < 0.0 || u > b.close_s + b.hold_s + b.open_s) continue;
        double x = 1.0;
        if (u < b.close_s) x = smoothstep(u / b.close_s);
        else if (u > b.close_s + b.hold_s) x = 1.0 - smoothstep((u - b.close_s - b.hold_s) / b.open_s);
        w = std::max(w, x);
    }
    return w;
}

SpeechTimeline speech_timeline(const std::vector<VisemeSegment>& segments, double duration_s, const SpeechTimelineOptions& o) {
    if (!(o.fps > 0.0) || !std::isfinite(o.fps)) throw_error(ErrorCode::kInvalidArgument, "fps must be a positive number");
    if (!(duration_s >= 0.0) || !std::isfinite(duration_s)) throw_error(ErrorCode::kInvalidArgument, "speech duration must be >= 0");
    if (!(o.cutoff_s >= 0.0)) throw_error(ErrorCode::kInvalidArgument, "dominance cutoff must be >= 0");
    SpeechTimeline tl;
    tl.fps = o.fps;
    tl.duration_s = duration_s;
    tl.segments = segments;
    for (int v = 1; v < kVisemeCount; ++v) tl.poses.push_back(viseme_pose(v));
    tl.poses.emplace_back(kBlinkPose);
    for (const auto& e : o.expression) {
        if (!(e.weight >= 0.0 && e.weight <= 1.0))
            throw_error(ErrorCode::kInvalidArgument, "expression weight of " + e.pose + " is outside 0..1");
        if (std::find(tl.poses.begin(), tl.poses.end(), e.pose) != tl.poses.end())
            throw_error(ErrorCode::kInvalidArgument, "'" + e.pose + "' is a viseme or the blink, not an expression (or is given twice)");
        tl.poses.push_back(e.pose);
    }
    if (o.blinks) tl.blinks = schedule_blinks(duration_s, o.blink_seed);
    const auto frames = static_cast<Eigen::Index>(std::ceil(duration_s * o.fps - 1e-9)) + 1;
    tl.times_s.resize(static_cast<std::size_t>(frames));
    tl.weights = Eigen::MatrixXd::Zero(frames, static_cast<Eigen::Index>(tl.poses.size()));
    std::size_t first = 0;
    double w[kVisemeCount - 1];
    for (Eigen::Index f = 0; f < frames; ++f) {
        const double t = static_cast<double>(f) / o.fps;
        tl.times_s[static_cast<std::size_t>(f)] = t;
        weights_into(segments, first, t, o, w);
        for (int k = 0; k < kVisemeCount - 1; ++k) tl.weights(f, k) = w[k];
        if (!tl.blinks.empty()) tl.weights(f, tl.blink_column()) = blink_weight(tl.blinks, t);
        // The expression eases in at the start and out at the end (held in between).
        const double ramp = o.expression_ramp_s > 0.0
                                ? smoothstep(std::min(t, duration_s - t) / o.expression_ramp_s)
                                : 1.0;
        for (std::size_t e = 0; e < o.expression.size(); ++e)
            tl.weights(f, kVisemeCount + static_cast<Eigen::Index>(e)) = o.expression[e].weight * ramp;
    }
    return tl;
}

void blend_active_into(const PackedPoses& poses, const Eigen::VectorXd& weights, Positions& out) {
    const Eigen::Index n = poses.neutral.size();
    out.resize(poses.neutral.rows(), 3);
    Eigen::Index active[64];
    float w[64];
    int m = 0;
    for (Eigen::Index k = 0; k < weights.size(); ++k)
        if (weights(k) != 0.0) {
            if (m == 64) {  // more than 64 poses at once: the dense product is as good
                blend_into(poses, weights, out);
                return;
            }
            active[m] = k;
            w[m++] = static_cast<float>(weights(k));
        }
    // Blocks small enough for the float sum to stay in L1 (as blend_into does).
    constexpr Eigen::Index kBlock = 1536;
    Eigen::Matrix<float, kBlock, 1> sum;
    for (Eigen::Index b = 0; b < n; b += kBlock) {
        const Eigen::Index len = std::min(kBlock, n - b);
        sum.head(len).setZero();
        for (int j = 0; j < m; ++j) sum.head(len) += w[j] * poses.displacements.col(active[j]).segment(b, len);
        Eigen::Map<Eigen::VectorXd>(out.data() + b, len) =
            Eigen::Map<const Eigen::VectorXd>(poses.neutral.data() + b, len) + sum.head(len).cast<double>();
    }
}

std::string speech_timeline_json(const SpeechTimeline& tl, const std::vector<PhonemeEvent>& phonemes) {
    using nlohmann::json;
    json j;
    j["fps"] = tl.fps;
    j["duration_s"] = tl.duration_s;
    j["poses"] = tl.poses;
    json ph = json::array();
    for (const auto& p : phonemes) ph.push_back({{"phoneme", p.phoneme}, {"t", p.t_s}});
    j["phonemes"] = ph;
    json seg = json::array();
    for (const auto& s : tl.segments)
        seg.push_back({{"viseme", s.viseme}, {"name", viseme_names()[static_cast<std::size_t>(s.viseme)]}, {"start_s", s.start_s},
                       {"end_s", s.end_s}, {"phonemes", s.phonemes}});
    j["segments"] = seg;
    json bl = json::array();
    for (const auto& b : tl.blinks) bl.push_back({{"start_s", b.start_s}, {"duration_s", b.close_s + b.hold_s + b.open_s}});
    j["blinks"] = bl;
    json frames = json::array();
    for (Eigen::Index f = 0; f < tl.weights.rows(); ++f) {
        json vis = json::object(), expr = json::object();
        for (int k = 0; k < kVisemeCount - 1; ++k)
            if (tl.weights(f, k) > 0.0) vis[viseme_names()[static_cast<std::size_t>(k + 1)]] = tl.weights(f, k);
        for (std::size_t e = kVisemeCount; e < tl.poses.size(); ++e) expr[tl.poses[e]] = tl.weights(f, static_cast<Eigen::Index>(e));
        frames.push_back({{"t", tl.times_s[static_cast<std::size_t>(f)]}, {"visemes", vis}, {"expression", expr},
                          {"blink", tl.weights(f, tl.blink_column())}});
    }
    j["frames"] = frames;
    return j.dump(1);
}

}  // namespace facestation::processing
