// Photometric refinement of an expression's correspondence: the subdivision result
// slides tangentially where skin stretches, and the geometry cannot see along the surface (NICP gained
// 0.03 mm), but the skin's texture can. The expression's colour image is resampled over the corresponded
// mesh's parametrisation, with the neutral's own colour image as the common chart (each pixel of the
// neutral's face -> its corresponded triangle and barycentrics -> the same point of the corresponded
// expression -> its pixel there); dense optical flow (OpenCV's DIS) between the neutral and that
// resampled image is then the sliding left, in neutral pixels. Forward-backward consistency weights it,
// a screened smoothing over the mesh spreads it, and each vertex moves to the flowed point's pixel in
// the expression image, back-projected onto the raw expression scan: a move along the scan's surface.
// Vertices over holes of the scan, or whose pixel is not on it, keep their bare positions and are flagged.
#pragma once

#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/range_image.h"
#include "facestation/core/stats.h"
#include "facestation/processing/correspondence.h"

namespace facestation::processing {

// A scan as the photometric refinement sees it: the raw mesh, with uv into its registered colour image
// (scan_mesh.h's convention: uv = ((col + 0.5) / width, 1 - (row + 0.5) / height)), and that image.
struct FlowScan {
    const Mesh* raw = nullptr;
    const ColourImage* colour = nullptr;
    // Its colour-to-range misregistration if already estimated (the neutral's, reused between the
    // expressions of a subject); otherwise refine_photometric estimates it when the options ask.
    const struct Misregistration* misregistration = nullptr;
};

// A scan's colour image is taken at one instant and its range rows over the sweep; if the head moves
// meanwhile, each raw vertex's uv points where the colour image shows another point of the skin. Model:
// the head moves rigidly at a constant twist over the sweep (omega, v per sweep; small angles), the colour
// frame is taken at the sweep's start (range row 0), a vertex X of sweep fraction s (its colour row /
// height) belongs at the pixel of X - s (omega x (X - c) + v), c the scan's centroid. The twist is found
// by Gauss-Newton, coarse to fine, on the colour image's luminance (linear light) against a shading
// model fitted at the same time (a + b . n of the raw mesh's vertex normals: two lamps in front of the
// face light it nearly linearly in the normal), with robust weights for albedo features, shadows and
// highlights. Needs no lamp positions.
struct MisregistrationOptions {
    int levels = 3;                   // coarse to fine: blur sigma 4, 2, 1 px
    int iterations_per_level = 6;
    double robust_scale = 0.05;       // Cauchy scale of the shading residual (linear light, 0..1)
    int vertex_step = 2;              // every n-th raw vertex
    double max_shift_px = 25.0;       // a larger estimate is refused (offsets zero)
};

struct Misregistration {
    std::vector<Eigen::Vector2d> offset_px;  // per raw vertex: add to its uv's pixel
    Eigen::Vector3d omega = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();  // per sweep (rad, mm)
    double max_px = 0.0, mean_px = 0.0;      // size of the offsets
    double residual_before = 0.0, residual_after = 0.0;  // robust shading residual at zero and at the estimate
    bool used = false;                       // false: no estimate (too few vertices, diverged): offsets zero
};

// Throws Error(kInvalidArgument) for a scan without uv or a colour image whose size does not match.
Misregistration estimate_misregistration(const Mesh& raw, const ColourImage& colour, const MisregistrationOptions& options = {});

enum class FlowBias { kNone, kLandmarks, kAllVertices };

struct PhotometricOptions {
    // Outer passes: resample, flow, move; the next pass resamples with the moved vertices.
    int iterations = 2;
    // DIS (Kroeger et al. 2016) at OpenCV's medium preset, at the image's full 640 x 480 resolution
    // (finest scale 0); patch size and stride in pixels.
    int patch_size = 12;
    int patch_stride = 3;
    int finest_scale = 0;
    // The flow runs on the bounding box of the neutral's face pixels grown by this margin (pixels), not
    // the whole image: the rest has no vertex to move.
    int roi_margin_px = 32;
    // Shading changes with the expression (the skin turns against the lamps); each image is normalised
    // to zero local mean and unit local contrast over a Gaussian of this sigma (pixels) before the flow.
    double normalise_sigma_px = 6.0;
    double prefilter_sigma_px = 1.0;  // Gaussian before the normalisation (sensor noise)
    double contrast_floor = 4.0;      // local contrast below this (in the channel's 0..255 units) counts as flat
    bool chromaticity = false;        // flow on the red share r / (r + g + b) instead of grey
    // A vertex's flow counts only if the backward flow brings it back within this many pixels.
    double max_inconsistency_px = 0.5;
    double max_flow_px = 15.0;
    // Screened smoothing over the mesh's edges: min sum w_i |f_i - o_i|^2 + smoothing sum_edges |f_i - f_j|^2,
    // by this many Jacobi sweeps; vertices with no consistent flow take their neighbours'.
    double smoothing = 2.0;
    int smoothing_iterations = 20;
    // A corresponded vertex farther than this from its raw scan is over a hole (kept, flagged).
    double max_surface_distance_mm = 1.0;
    // A vertex moved farther than this is kept (a flow outlier the smoothing could not absorb).
    double max_move_mm = 6.0;
    // The 48 landmark vertices move too: clicked landmarks carry the operator's error into the bare result.
    bool move_landmarks = true;
    // Take off each pass's flow an affine field: the colour image's misregistration against its raw
    // mesh (the head drifts during the laser sweep; the colour is taken at one instant), which the flow
    // cannot tell from sliding. Fitted at the landmark vertices or at every consistent vertex; on the
    // simulated scans (joy, sadness, surprise of one person) all vertices did better (1.37 / 3.48 mm
    // mean / p95 on joy against 1.77 / 4.05 from the landmarks and 2.64 / 5.24 with none).
    FlowBias bias = FlowBias::kAllVertices;
    // Each scan's own colour-to-range misregistration, estimated from its shading before the flow
    // (estimate_misregistration below) and taken off its uv, so that the flow sees the sliding only.
    bool estimate_misregistration = true;
    MisregistrationOptions misregistration;
    // No folding: after each pass, every triangle's smallest angle must stay at or above the smaller of
    // min_angle_deg and min_angle_fraction x its angle in the input (bare) result, and no triangle may
    // turn over against the input; the vertices of a triangle that would break this go back to where
    // the previous pass left them (the input, on the first pass) until none does.
    double min_angle_deg = 10.0;
    double min_angle_fraction = 0.5;
};



// Throws Error(kInvalidArgument) naming the bad parameter.
void validate_photometric_options(const PhotometricOptions& options);

struct PhotometricResult {
    Positions V;             // #V x 3 mm, the expression scan's frame; same order as the bare result
    std::vector<char> kept;  // per vertex: 1 if it kept its bare position (hole, not seen, fallback)
    int kept_count = 0;
    int iterations = 0;
    double consistent_share = 0.0;  // vertices with a forward-backward consistent flow, last pass
    DistanceStats flow_px;          // |flow| at the consistent vertices, last pass
    DistanceStats inconsistency_px; // forward-backward residual at the observed vertices, last pass
    DistanceStats moved_mm;         // how far the refinement moved the vertices from the bare result
    int bias_landmarks = 0;         // landmark vertices the misregistration was fitted to, last pass
    double bias_px = 0.0;           // that field's size at the chart's centre, last pass
    int fold_reverted = 0;          // vertex moves the fold guard undid, all passes
    double min_angle_deg = 0.0;     // smallest triangle angle of the result
    double misregistration_px[2] = {0.0, 0.0};  // mean estimated colour offset of the neutral and the expression
    double flow_ms = 0.0;           // time in DIS
    double total_ms = 0.0;
};

// Refines `bare` (an expression's correspondence, vertices on or near `expression.raw`, its frame) against
// `neutral_V` (the same subject's corresponded neutral, on `neutral.raw`, same topology `F`). Throws
// Error(kInvalidArgument) for bad options, sizes that do not match, or a scan without uv or colour.
PhotometricResult refine_photometric(const Positions& neutral_V, const Triangles& F, const FlowScan& neutral,
                                     const CorrespondenceResult& bare, const FlowScan& expression,
                                     const PhotometricOptions& options = {});

}  // namespace facestation::processing
