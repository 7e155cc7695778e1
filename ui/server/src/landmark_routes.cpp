// The landmark editor's routes: a capture's newest landmark set, the check of landmarks being placed
// against the landmarks model, a new manual set (which queues reprocessing), the captures waiting for
// a review, and the base face the editor draws.
#include <cmath>

#include "facestation/capture/landmark_models.h"
#include "facestation/capture/processing_jobs.h"
#include "facestation/processing/auto_landmarks.h"
#include "facestation/processing/base_face.h"
// Last (server_state.h): it includes httplib.
#include "server_state.h"

namespace facestation::server {

namespace {

// 48 landmarks [x, y, z] in mm from a request body; 400 otherwise.
Positions landmark_positions(const json& pos) {
    if (!pos.is_array() || pos.size() != static_cast<std::size_t>(processing::BaseFace::kLandmarkCount))
        fail(400, "bad_request", "positions must be 48 [x, y, z] points in mm");
    Positions p(processing::BaseFace::kLandmarkCount, 3);
    for (int i = 0; i < processing::BaseFace::kLandmarkCount; ++i)
        for (int k = 0; k < 3; ++k) {
            const double v = pos.at(static_cast<std::size_t>(i)).at(static_cast<std::size_t>(k)).get<double>();
            if (!std::isfinite(v) || std::abs(v) > 5000) fail(400, "bad_request", "a landmark coordinate is out of range");
            p(i, k) = v;
        }
    return p;
}

}  // namespace

void StationServer::Impl::landmark_routes() {
    get("/api/base-face", [this](const httplib::Request& req, httplib::Response& res) {
        (void)require_operator(req);
        const auto& b = processing::base_face();
        json lm = json::array(), tri = json::array();
        for (const auto& l : b.landmarks) lm.push_back({{"name", l.name}, {"description", l.description}});
        for (Eigen::Index t = 0; t < b.triangles.rows(); ++t) tri.push_back({b.triangles(t, 0), b.triangles(t, 1), b.triangles(t, 2)});
        send_json(res, {{"landmarks", lm}, {"triangles", tri}});
    });
    get(R"(/api/captures/(\d+)/landmarks)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        auto cat = catalogue(c);
        const auto cap = cat.records().capture(storage::CaptureId(id_at(req, 1)));
        const auto sets = cat.records().landmarks(cap.id);
        if (sets.empty()) fail(404, "not_found", "capture " + std::to_string(cap.id.value) + " has no landmarks");
        const auto& s = sets.back();
        json pos = json::array();
        for (Eigen::Index i = 0; i < s.positions.rows(); ++i) pos.push_back({s.positions(i, 0), s.positions(i, 1), s.positions(i, 2)});
        json out{{"set", s.id.value}, {"sets", sets.size()}, {"source", storage::to_string(s.source)}, {"author", s.author},
                 {"names", s.names}, {"positions", pos}, {"review", storage::to_string(s.review)}, {"review_reasons", s.review_reasons}};
        // An automatic fit: its model and confidences, which the editor colours the landmarks by.
        if (s.model) out["model"] = s.model->value;
        if (!s.confidence.empty()) out["confidence"] = s.confidence;
        if (s.overall_confidence) out["overall_confidence"] = *s.overall_confidence;
        send_json(res, out);
    });
    // The captures whose newest landmarks wait for an operator (automatic fits below their threshold,
    // kept by a kiosk enrolment), for the console's review list.
    get("/api/landmark-reviews", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        auto cat = catalogue(c);
        json out = json::array();
        for (const auto id : cat.records().captures_needing_landmark_review()) {
            const auto cap = cat.records().capture(id);
            const auto sets = cat.records().landmarks(id);
            out.push_back({{"capture", id.value},
                           {"subject", cap.subject.value},
                           {"pseudonym", cat.registry().subject(cap.subject).pseudonym},
                           {"pose", cap.pose},
                           {"overall_confidence", sets.back().overall_confidence.value_or(0.0)},
                           {"reasons", sets.back().review_reasons}});
        }
        send_json(res, {{"reviews", out}});
    });
    post(R"(/api/captures/(\d+)/landmarks)", [this](const httplib::Request& req, httplib::Response& res) {
        const auto [c, body] = operator_post(req);
        auto cat = catalogue(c);
        const auto cap = cat.records().capture(storage::CaptureId(id_at(req, 1)));
        const auto& base = processing::base_face();
        storage::LandmarkSet set;
        set.capture = cap.id;
        set.source = storage::LandmarkSource::kManual;
        set.author = c.session.operator_name;
        set.review = storage::LandmarkReview::kReviewed;  // a person placed them: they may train the landmarks model
        set.positions = landmark_positions(body.at("positions"));
        for (int i = 0; i < 48; ++i) set.names.push_back(base.landmarks[static_cast<std::size_t>(i)].name);
        std::int64_t set_id = 0, job_id = 0;
        cat.write_batch([&] {
            set_id = cat.records().add_landmarks(set).value;
            job_id = cat.job_queue().enqueue_job(capture::kProcessSubjectJob, cap.subject, std::nullopt).value;
        });
        audit(c, "operator.landmarks_edit", "capture", cap.id.value, {{"set", set_id}, {"job", job_id}, {"moved", body.value("moved", 0)}});
        live.kick_processing();
        send_json(res, {{"set", set_id}, {"job", job_id}});
    });
    // The editor's check of landmarks being placed: those far from where the catalogue's landmarks
    // model expects them (processing::landmark_deviations), to warn before they are saved.
    post(R"(/api/captures/(\d+)/landmarks/check)", [this](const httplib::Request& req, httplib::Response& res) {
        const auto [c, body] = operator_post(req);
        auto cat = catalogue(c);
        (void)cat.records().capture(storage::CaptureId(id_at(req, 1)));
        const Positions p = landmark_positions(body.at("positions"));
        json out{{"model", nullptr}, {"warnings", json::array()}};
        std::optional<capture::StoredLandmarkModel> model;
        try {
            model = capture::find_landmark_model(cat);
        } catch (const Error& e) {
            out["model_error"] = e.what();  // stale or unreadable: nothing to check against
        }
        if (model) {
            out["model"] = model->info.name;
            const auto& base = processing::base_face();
            for (const auto& d : processing::landmark_deviations(model->model, p))
                if (d.far())
                    out["warnings"].push_back({{"landmark", d.landmark}, {"name", base.landmarks[static_cast<std::size_t>(d.landmark)].name},
                                               {"distance_mm", d.distance_mm}, {"limit_mm", d.limit_mm}});
        }
        send_json(res, out);
    });
}

}  // namespace facestation::server
