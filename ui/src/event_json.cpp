// The JSON form of station events (event_json.h): the common fields, then each detail type's own.
#include "facestation/ui/event_json.h"

#include <cmath>

namespace facestation::ui {

namespace {

using nlohmann::json;

// Confidences to 0.001: what a screen colours by, without 17 digits per landmark on the stream.
json rounded(const std::vector<double>& values) {
    json out = json::array();
    for (double v : values) out.push_back(std::round(v * 1000.0) / 1000.0);
    return out;
}

struct DetailJson {
    json operator()(const std::monostate&) const { return json::object(); }
    json operator()(const capture::Prompt& p) const {
        return {{"english", p.english}, {"portuguese", p.portuguese}, {"example_image", p.example_image}};
    }
    json operator()(const capture::LandmarkPlacement& p) const {
        if (!p.automatic) return {{"auto", false}};
        return {{"auto", true}, {"model", p.model}, {"name", p.name}, {"subjects", p.subjects}};
    }
    json operator()(const capture::LostPoses& l) const { return {{"lost", l.poses}}; }
    json operator()(const capture::LandmarkReviewRequest& r) const {
        if (r.fallback) return {{"reviewer", r.reviewer}, {"reasons", r.reasons}, {"fallback", true}};
        return {{"reviewer", r.reviewer},
                {"overall_confidence", r.overall_confidence},
                {"confidence", rounded(r.confidence)},
                {"reasons", r.reasons},
                {"model", r.model},
                {"english", r.prompt.english},
                {"portuguese", r.prompt.portuguese}};
    }
    json operator()(const capture::QualityVerdict& v) const {
        json checks = json::array();
        for (const auto& c : v.checks)
            checks.push_back({{"name", c.name}, {"passed", c.passed}, {"value", c.value}, {"limit", c.limit}, {"reason", c.reason}});
        return {{"capture", v.capture}, {"checks", checks}};
    }
    json operator()(const capture::JobProgress& j) const {
        json out{{"job", j.job}, {"subject", j.subject}};
        if (j.total_ms) out["total_ms"] = *j.total_ms;
        return out;
    }
};

}  // namespace

nlohmann::json event_json(const capture::Event& e) {
    using capture::EventKind;
    json j{{"event", capture::event_kind_name(e.kind)}};
    if (!e.pose.empty()) j["pose"] = e.pose;
    if (e.attempt > 0) j["attempt"] = e.attempt;
    if (!e.step.empty()) j["step"] = e.step;
    if (e.kind == EventKind::kProgress) j["fraction"] = e.fraction;
    if (e.kind == EventKind::kCountdown) j["seconds"] = e.seconds;
    if (e.kind == EventKind::kQuality) j["passed"] = e.passed;
    if (!e.message.empty()) j["message"] = e.message;
    if (json detail = std::visit(DetailJson{}, e.detail); !detail.empty()) j["detail"] = std::move(detail);
    return j;
}

}  // namespace facestation::ui
