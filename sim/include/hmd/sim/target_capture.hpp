// Captures of flat calibration targets (checkerboards, circle grids) seen directly by the eye camera,
// with no headset optics in the path: the images of the camera-intrinsics calibration step.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "hmd/sim/scene.hpp"
#include "hmd/sim/sensor.hpp"

namespace hmd::sim {

/// A printed target in its own frame: features on the z = 0 plane at (i·pitch, j·pitch), i along +x,
/// j along +y; the camera sees the printed side from −z. Lengths mm.
struct PlanarTarget {
  enum class Kind { checkerboard, circles };
  Kind kind = Kind::circles;          ///< the default: its centres are found 3× more precisely than corners
  int columns = 11, rows = 8;         ///< inner corners (checkerboard) or circles (symmetric grid) along x, y
  double pitch = 3.5;                 ///< between neighbouring corners or circle centres, mm
  double circle_radius = 1.0;         ///< circles only, mm
  double black = 0.05, white = 0.85;  ///< reflectances of the print and the paper
  /// Empty when valid, else the rule broken. Needs columns ≠ rows in parity (one odd, one even) for a
  /// checkerboard so its orientation is unambiguous.
  std::string validate() const;
  std::vector<optics::Vec3> features() const;  ///< row-major (j outer, i inner), target frame, mm
  /// Reflectance at (x, y) on the target (mm): the squares or circles, and a white border one pitch wide
  /// round them; black outside the board (the board's edge).
  double reflectance(double x, double y) const;
  /// The board's outline, mm: [x0, x1] × [y0, y1] in the target frame.
  std::array<double, 4> extent() const;
  static Kind parse_kind(const std::string& name);  ///< "checkerboard" or "circles"; throws InputError
  std::string kind_name() const;                    ///< the --pattern word
  std::string describe() const;                     ///< "13x8 checkerboard", "11x8 circle grid"
};

/// Renders the camera's view of the target, lit evenly so that white paper reaches `white_level` of
/// full scale at the image centre, then exposes it on the camera's sensor (noise, vignetting,
/// quantisation). Each pixel averages `samples_per_axis`² sub-pixel rays through the camera model,
/// distortion included (a box filter over the pixel).
SensorImage capture_target(const EyeCamera& camera, double wavelength_nm, const PlanarTarget& target,
                           const Pose& camera_from_target, std::uint64_t seed, int samples_per_axis = 4,
                           double white_level = 0.75);

/// `count` target poses for an intrinsics calibration, from `seed` alone: the board spans 40–75 % of
/// the image width (as if square-on), tilted up to 55° about a random axis (more often strongly: the
/// tilt's square is uniform) and turned up to ±20° in its plane, its centre anywhere in the middle
/// 70 % of the image; the whole board, border included, lies 2 px inside the sensor.
std::vector<Pose> calibration_views(const optics::Camera& camera, const PlanarTarget& target, int count,
                                    std::uint64_t seed);

}  // namespace hmd::sim
