// The front end (ui/web) and three.js as files, the security headers of every response, and the
// pose examples the kiosk's prompts show (rendered once from the face model, then cached).
#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/core/pose.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/mesh_render.h"
#include "facestation/sim/expression_recipes.h"
#include "facestation/sim/person.h"
#include "facestation/sim/resampled_face.h"
// Last (server_state.h): it includes httplib.
#include "server_state.h"

namespace facestation::server {

namespace {

std::string example_png(StationServer::Impl& s, const std::string& pose) {
    std::lock_guard lock(s.cache_mutex);
    auto it = s.example_pngs.find(pose);
    if (it != s.example_pngs.end()) return it->second;
    const auto p = parse_pose(pose);
    if (!p) fail(404, "not_found", "no pose \"" + pose + "\"");
    // An average face (identity weights 0) making the pose as person 0 makes it: the example the
    // prompt shows, rendered from the face model.
    const auto& model = processing::default_face_model();
    const sim::Person person = sim::make_person(model, 0);
    const auto variation = sim::scan_variation(model, person, *p, 0);
    const Mesh face = sim::face_area(model, Eigen::VectorXd::Zero(person.identity_weights.size()), variation.expression_weights);
    processing::RenderOptions ro;
    ro.width = 320;
    ro.height = 400;
    ro.background = {246, 246, 248};
    const std::string png = encode_png(processing::render_mesh(face, ro));
    s.example_pngs[pose] = png;
    return png;
}

}  // namespace

void StationServer::Impl::static_routes() {
    http.set_default_headers({{"Content-Security-Policy",
                               "default-src 'self'; img-src 'self' blob: data:; connect-src 'self' blob: data:; style-src 'self' 'unsafe-inline'; "
                               "script-src 'self' 'unsafe-inline'; frame-ancestors 'none'"},
                              {"X-Content-Type-Options", "nosniff"},
                              {"Referrer-Policy", "no-referrer"}});
    http.set_file_extension_and_mimetype_mapping("mjs", "text/javascript");
    http.set_file_extension_and_mimetype_mapping("glb", "model/gltf-binary");
    if (!http.set_mount_point("/app", options.web_root.string()))
        throw_error(ErrorCode::kNotFound, "the front end is not in " + options.web_root.string());
    if (!http.set_mount_point("/vendor/three", (options.modules_root / "three").string()))
        throw_error(ErrorCode::kNotFound, "three.js is not in " + (options.modules_root / "three").string() + ": run scripts/setup");

    http.Get("/", [this](const httplib::Request&, httplib::Response& res) {
        res.set_redirect(options.kiosk ? "/app/kiosk/index.html" : "/app/console/index.html");
    });
    get(R"(/api/examples/([a-z_]+)\.png)", [this](const httplib::Request& req, httplib::Response& res) {
        (void)require_session(req);
        res.set_header("Cache-Control", "max-age=3600");
        res.set_content(example_png(*this, req.matches[1].str()), "image/png");
    });
}

}  // namespace facestation::server
