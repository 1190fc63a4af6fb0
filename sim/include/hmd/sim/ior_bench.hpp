// The lens-IOR bench (calibration step 4, paper §4.1 and Fig. 6): a camera on the lens's axis looks
// through the lens at a printed ring pattern (50 mm outer diameter) at known distances behind it.
// Coordinates: the lens system frame (eye-side vertex at the origin, +z through the lens), mm.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hmd/optics/camera.hpp"
#include "hmd/optics/chain.hpp"
#include "hmd/optics/system.hpp"
#include "hmd/sim/scene.hpp"
#include "hmd/sim/sensor.hpp"

namespace hmd::sim {

struct IorBench {
  optics::Camera camera;        ///< on the axis at z = −camera_distance, looking along +z
  double camera_distance = 60;  ///< mm, to the lens's eye-side vertex
  /// Edges of the bullseye (black inside the first, then alternating), mm; the last is the outer edge.
  std::vector<double> ring_radii = {2.5, 5.0, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0, 22.5, 25.0};
  double pattern_distance = 30;  ///< mm, from the lens's last vertex to the pattern
  std::string validate() const;  ///< empty when valid
};

/// The lens as a chain at `wavelength_nm`, with the glass's index replaced by `ior` when given.
optics::Chain bench_lens(const optics::System& lens, double wavelength_nm,
                         std::optional<double> ior = std::nullopt);

/// Where a pixel's ray meets the pattern plane after the lens (x, y in mm); empty when it misses the
/// lens's aperture (the lens holder is black) or does not reach the plane.
std::optional<optics::Vec2> bench_pattern_point(const IorBench& bench, const optics::System& lens,
                                                const optics::Chain& chain, const optics::Vec2& pixel);

/// Renders one view (4 × 4 sub-pixel rays, white paper at 75 % of full scale, the sensor model).
SensorImage capture_ior_view(const IorBench& bench, const optics::System& lens, const optics::Chain& chain,
                             const Sensor& sensor, double wavelength_nm, std::uint64_t seed);

}  // namespace hmd::sim
