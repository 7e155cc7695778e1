// The JSON files operators and scripts hand the station, read as hostile input: animation timelines
// (parse_timeline, and the frames they ask for) and landmark files (parse_landmarks). No face model
// needed, so that the sanitizer build of the file readers (tests/sanitize) runs them too.
#include <gtest/gtest.h>

#include <functional>
#include <nlohmann/json.hpp>

#include "expect_invalid.h"
#include "facestation/core/error.h"
#include "facestation/processing/animation.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/landmark_file.h"

using namespace facestation;
using namespace facestation::processing;
using facestation::testing::expect_invalid;

namespace {

// 48 landmarks spread over a 70 x 50 mm patch with some depth: a plausible, non-degenerate set.
LandmarkPositions spread_landmarks() {
    LandmarkPositions P(BaseFace::kLandmarkCount, 3);
    for (int i = 0; i < BaseFace::kLandmarkCount; ++i) P.row(i) << (i % 8) * 10.0 - 35.0, (i / 8) * 10.0 - 25.0, (i % 3) * 2.0;
    return P;
}

}  // namespace

TEST(Timeline, ParsesSamplesAndRoundTrips) {
    const Timeline t = parse_timeline(R"({"fps": 10, "curve": "linear", "keys": [
        {"t": 0, "weights": {"joy": 0}},
        {"t": 1, "weights": {"joy": 1, "surprise": 0.5}},
        {"t": 1.5, "weights": {"surprise": 1}}]})");
    EXPECT_EQ(timeline_poses(t), (std::vector<std::string>{"joy", "surprise"}));
    EXPECT_DOUBLE_EQ(timeline_duration(t), 1.5);
    const auto mid = sample_timeline(t, 0.5);
    EXPECT_NEAR(mid[0].weight, 0.5, 1e-12);
    EXPECT_NEAR(mid[1].weight, 0.25, 1e-12);  // surprise missing at t = 0: weight 0 there
    const auto late = sample_timeline(t, 1.25);
    EXPECT_NEAR(late[0].weight, 0.5, 1e-12);
    EXPECT_NEAR(late[1].weight, 0.75, 1e-12);
    EXPECT_NEAR(sample_timeline(t, 9.0)[1].weight, 1.0, 1e-12);  // held after the last key
    const TimelineSamples s = sample_frames(t);                   // the timeline's own 10 fps
    ASSERT_EQ(s.weights.rows(), 16);
    EXPECT_NEAR(s.times_s.back(), 1.5, 1e-12);
    EXPECT_NEAR(s.weights(10, 0), 1.0, 1e-12);
    EXPECT_NEAR(s.weights(15, 1), 1.0, 1e-12);
    EXPECT_EQ(sample_frames(t, 30.0).weights.rows(), 46);  // any rate: 1.5 s at 30 fps
    const Timeline back = parse_timeline(timeline_to_json(t));
    ASSERT_EQ(back.keys.size(), t.keys.size());
    EXPECT_TRUE(sample_frames(back).weights.isApprox(s.weights));
}

TEST(Timeline, EaseCurveKeepsKeysAndSlowsNearThem) {
    const Timeline t = parse_timeline(R"({"curve": "ease", "keys": [{"t": 0, "weights": {"joy": 0}}, {"t": 2, "weights": {"joy": 1}}]})");
    EXPECT_DOUBLE_EQ(t.fps, 30.0);
    EXPECT_NEAR(sample_timeline(t, 0.0)[0].weight, 0.0, 1e-15);
    EXPECT_NEAR(sample_timeline(t, 1.0)[0].weight, 0.5, 1e-12);
    EXPECT_NEAR(sample_timeline(t, 2.0)[0].weight, 1.0, 1e-15);
    EXPECT_LT(sample_timeline(t, 0.2)[0].weight, 0.1);
}

TEST(Timeline, BadInputGivesClearErrors) {
    expect_invalid([] { parse_timeline("{"); }, "not valid JSON");
    expect_invalid([] { parse_timeline("[]"); }, "expected a JSON object");
    expect_invalid([] { parse_timeline(R"({"fps": 30})"); }, "\"keys\" must be an array");
    expect_invalid([] { parse_timeline(R"({"keys": []})"); }, "no keys");
    expect_invalid([] { parse_timeline(R"({"keys": [{"t": 1, "weights": {}}, {"t": 0.5, "weights": {}}]})"); },
                   "key 1 at 0.5 s is not after key 0 at 1 s");
    expect_invalid([] { parse_timeline(R"({"keys": [{"t": 1, "weights": {}}, {"t": 1, "weights": {}}]})"); },
                   "increasing time order");
    expect_invalid([] { parse_timeline(R"({"keys": [{"t": -1, "weights": {}}]})"); }, "must be >= 0");
    expect_invalid([] { parse_timeline(R"({"keys": [{"weights": {}}]})"); }, "has no \"t\"");
    expect_invalid([] { parse_timeline(R"({"keys": [{"t": 0, "weights": {"joy": "high"}}]})"); },
                   "weight of 'joy' is not a number");
    expect_invalid([] { parse_timeline(R"({"keys": [{"t": 0, "weights": {"joy": 2}}]})"); }, "between 0 and 1");
    expect_invalid([] { parse_timeline(R"({"fps": 0, "keys": [{"t": 0, "weights": {}}]})"); }, "fps must be a positive");
    expect_invalid([] { parse_timeline(R"({"curve": "cubic", "keys": [{"t": 0, "weights": {}}]})"); }, "unknown curve 'cubic'");
    expect_invalid([] { parse_timeline(R"({"key": [], "keys": [{"t": 0, "weights": {}}]})"); }, "unknown member \"key\"");
    expect_invalid([] { parse_timeline(R"({"keys": [{"t": 0, "weight": {}}]})"); }, "unknown member \"weight\"");
}

TEST(Timeline, SizesBeyondTheLimitsAreRefusedBeforeAnyFrameIsMade) {
    // "t": 1e9 and "fps": 1e9 once asked for billions of frames and ended in std::bad_alloc.
    expect_invalid([] { parse_timeline(R"({"keys": [{"t": 0, "weights": {}}, {"t": 1e9, "weights": {}}]})"); }, "beyond the limit of 600 s");
    expect_invalid([] { parse_timeline(R"({"fps": 1e9, "keys": [{"t": 0, "weights": {}}]})"); }, "above the limit of 240");
    const Timeline ok = parse_timeline(R"({"keys": [{"t": 0, "weights": {}}, {"t": 600, "weights": {}}]})");
    expect_invalid([&] { sample_frames(ok, 1e9); }, "is above the limit of 240");
    EXPECT_EQ(sample_frames(ok, 1.0).weights.rows(), 601);
    std::string many = R"({"keys": [)";
    for (int i = 0; i <= 100000; ++i) many += (i ? "," : "") + std::string(R"({"t":)") + std::to_string(i * 0.001) + R"(,"weights":{}})";
    many += "]}";
    expect_invalid([&] { parse_timeline(many); }, "100001 keys, more than the limit of 100000");
    expect_invalid([] { parse_timeline(std::string(5u << 20, ' ')); }, "bytes of JSON, more than the limit");
}

TEST(LandmarkFile, ReadsWhatItWritesInAnyUnits) {
    const LandmarkPositions P = spread_landmarks();
    const std::string text = format_landmarks(P);
    EXPECT_TRUE(parse_landmarks(text, "lm.json").isApprox(P));
    auto j = nlohmann::json::parse(text);
    j["units"] = "cm";
    for (auto& l : j["landmarks"])
        for (auto& x : l["position"]) x = x.get<double>() / 10.0;
    EXPECT_TRUE(parse_landmarks(j.dump(), "lm.json").isApprox(P));
}

TEST(LandmarkFile, BadInputNamesTheLandmark) {
    const auto j = nlohmann::json::parse(format_landmarks(spread_landmarks()));
    const std::string first = j["landmarks"][0]["name"];
    try {
        parse_landmarks("{\"landmarks\": [", "lm.json");
        ADD_FAILURE() << "accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kCorrupt) << e.what();
    }
    auto edited = [&](const std::function<void(nlohmann::json&)>& edit) {
        nlohmann::json k = j;
        edit(k);
        return k.dump();
    };
    expect_invalid([&] { parse_landmarks(edited([](auto& k) { k["landmarks"].erase(0); }), "lm.json"); }, "\"" + first + "\" is missing");
    expect_invalid([&] { parse_landmarks(edited([&](auto& k) { k["landmarks"][1]["name"] = first; }), "lm.json"); },
                   "\"" + first + "\" appears twice");
    expect_invalid([&] { parse_landmarks(edited([](auto& k) { k["landmarks"][0]["name"] = "nose_bridge_tip"; }), "lm.json"); },
                   "unknown landmark \"nose_bridge_tip\"");
    expect_invalid([&] { parse_landmarks(edited([](auto& k) { k["landmarks"][0]["position"] = {1, 2}; }), "lm.json"); },
                   "needs a position [x, y, z]");
    expect_invalid([&] { parse_landmarks(edited([](auto& k) { k["units"] = "in"; }), "lm.json"); }, "unknown units \"in\"");
    // Degenerate sets: every landmark on one point (a landmark named with the one it sits on), on one line.
    expect_invalid([&] { parse_landmarks(edited([](auto& k) { for (auto& l : k["landmarks"]) l["position"] = {1, 2, 3}; }), "lm.json"); },
                   "\" is at the same point as \"");
    expect_invalid([&] {
        parse_landmarks(edited([](auto& k) {
                            double x = 0;
                            for (auto& l : k["landmarks"]) l["position"] = {x += 1.5, 0, 0};
                        }),
                        "lm.json");
    }, "lie on one line");
    // Above the size limit: refused unread.
    expect_invalid([] { parse_landmarks(std::string(kMaxLandmarkFileBytes + 1, ' '), "big.json"); }, "more than");
}
