// Texture coordinates of a corresponded mesh into its scan's registered colour image, computed once
// when the scan is corresponded and stored with the mesh, so that nothing downstream meshes a raw scan
// again to texture a face.
#pragma once

#include "facestation/core/mesh.h"

namespace facestation::processing {

// Per vertex of `V` (points on or near `raw`), the uv of the closest point on `raw` interpolated in
// that raw triangle. `raw` must carry one uv per vertex (scan_mesh.h gives every range pixel the uv of
// its centre in the registered colour image). Throws Error(kInvalidArgument) when it has none.
//
// Closest point rather than a pinhole projection: the catalogue keeps no camera intrinsics (they are
// the device's, or the simulator's), while the raw mesh carries the registered uv of every range
// pixel; and corresponded vertices were projected onto that very surface, so the closest point is the
// vertex itself, sub-pixel (the nearest raw vertex would quantise uv to the range grid).
TexCoords texture_coordinates(const Mesh& raw, const Positions& V);

}  // namespace facestation::processing
