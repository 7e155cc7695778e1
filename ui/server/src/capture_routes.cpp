// One capture's images in the console and the kiosk: its scan in 3D (meshed from the range image,
// cached) and its colour image.
#include "facestation/core/image_io.h"
#include "facestation/processing/gltf_export.h"
#include "facestation/processing/scan_mesh.h"
#include "facestation/storage/capture_files.h"
// Last (server_state.h): it includes httplib.
#include "server_state.h"

namespace facestation::server {

namespace {

std::string scan_glb(StationServer::Impl& s, const storage::Catalogue& cat, const storage::Capture& c) {
    {
        std::lock_guard lock(s.cache_mutex);
        auto it = s.scan_glbs.find(c.id.value);
        if (it != s.scan_glbs.end()) return it->second;
    }
    const RangeImage range = storage::read_capture_range_image(cat, c);
    const ColourImage colour = storage::read_capture_colour_image(cat, c);
    processing::GltfFace face;
    face.neutral = processing::mesh_from_range_image(range, &colour).mesh;
    if (face.neutral.uv.rows() == face.neutral.V.rows()) face.texture = colour;
    std::string glb = processing::encode_glb(face);
    std::lock_guard lock(s.cache_mutex);
    if (s.scan_glbs.size() > 32) s.scan_glbs.erase(s.scan_glbs.begin());
    s.scan_glbs[c.id.value] = glb;
    return glb;
}

}  // namespace

void StationServer::Impl::capture_routes() {
    get(R"(/api/captures/(\d+)/scan\.glb)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_session(req);
        auto cat = catalogue(c);
        const auto cap = cat.records().capture(storage::CaptureId(id_at(req, 1)));
        require_subject_access(c, cap.subject.value);
        res.set_content(scan_glb(*this, cat, cap), "model/gltf-binary");
    });
    get(R"(/api/captures/(\d+)/colour\.png)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        auto cat = catalogue(c);
        const auto cap = cat.records().capture(storage::CaptureId(id_at(req, 1)));
        res.set_content(encode_png(storage::read_capture_colour_image(cat, cap)), "image/png");
    });
}

}  // namespace facestation::server
