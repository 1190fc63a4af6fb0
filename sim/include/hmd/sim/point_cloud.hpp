// Point clouds of a lens surface (calibration step 3): PLY (ASCII or binary little-endian, x/y/z as
// float or double; other vertex properties are skipped) and XYZ text ("x y z" a line, '#' comments,
// further columns ignored). Coordinates mm. And the simulated scan of a headset lens.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hmd/sim/scene.hpp"

namespace hmd::sim {

/// Throws InputError naming the file (and line or vertex) when it is missing, malformed, has no
/// points or a non-finite coordinate. The format follows the extension: .ply or .xyz / .txt.
std::vector<Vec3> read_point_cloud(const std::string& path);
/// Writes ASCII PLY (.ply) or XYZ (.xyz / .txt) atomically, 9 decimals (1 nm).
void write_point_cloud(const std::string& path, const std::vector<Vec3>& points);

struct LensScanOptions {
  int points = 20000;     ///< over both surfaces, before the holes are cut
  double noise_um = 5.0;  ///< σ of isotropic Gaussian noise on each coordinate
  int holes = 4;          ///< discs with no points (ink that did not take, occlusion)
  double hole_radius_mm = 4.0;
  std::uint64_t seed = 1;
  std::string validate() const;  ///< empty when valid, else the rule broken
};

/// A multi-view reconstruction of the inked lens (paper §4.1, Fig. 5b) as the simulator sees it:
/// points uniform in area over each surface's aperture, in the HMD frame, with noise and holes.
std::vector<Vec3> scan_lens(const Lens& lens, const LensScanOptions& options);

}  // namespace hmd::sim
