// Wire formats to BGR (OpenCV), shared by the V4L2 and simulated cameras so the simulation exercises
// the conversion the hardware path uses. Internal to drivers.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "facestation/drivers/camera.h"

namespace facestation::drivers::detail {

// Throws Error(kCorrupt) when the bytes do not make a width x height frame.
std::vector<std::uint8_t> to_bgr(PixelFormat format, std::span<const std::uint8_t> bytes, int width, int height);

// For the simulated camera: BGR -> wire format.
std::vector<std::uint8_t> from_bgr(PixelFormat format, std::span<const std::uint8_t> bgr, int width, int height);

}  // namespace facestation::drivers::detail
