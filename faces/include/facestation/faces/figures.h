// The demo's animation outputs and the paper's figures for a catalogue: per subject face.glb, Fig. 3
// (heat maps and displacement vectors), Fig. 4 (poses at 0..100 %), Fig. 5 (transfer), Fig. 8
// (caricature), a joy -> surprise video and figures.json describing them.
#pragma once

#include <filesystem>

namespace facestation::faces {

// Writes into out_dir: <pseudonym>/face.glb per processed subject (a morph target per pose, texture,
// every pose in turn), fig3-heatmaps.png, fig3-vectors.png, fig4-poses.png, fig5-transfer.png,
// fig8-caricature.png, animation-joy-surprise.mp4 (+ its timeline .json) and figures.json. Throws
// Error(kNotFound) when no subject of the catalogue in data_dir has displacement matrices.
void write_animation_outputs(const std::filesystem::path& data_dir, const std::filesystem::path& out_dir);

}  // namespace facestation::faces
