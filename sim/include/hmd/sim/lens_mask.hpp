// The lens mask M_L of the pupil tracker (Stengel et al. 2015 §5): the eye-camera pixels that see
// the eye through the headset lens, computed from the scene instead of a calibration image.
#pragma once

#include <cstdint>
#include <vector>

#include "hmd/sim/scene.hpp"

namespace hmd::sim {

/// Row-major width × height bytes: 255 where the camera's main path through the pixel centre
/// (mirror, then lens) ends on the eye or the skin round it (mask classes pupil, iris, sclera,
/// skin, lashes, caruncle), so pixels that see the lens holder, an LED, or nothing behind the lens are 0;
/// then eroded by `margin_px` (a disc) so the vignetted rim stays out.
std::vector<std::uint8_t> compute_lens_mask(const Scene& scene, int margin_px = 2);

}  // namespace hmd::sim
