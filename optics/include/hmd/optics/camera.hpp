// Pinhole camera with Brown–Conrady distortion. Camera frame: +x right, +y down, +z forward (OpenCV).
// Pixel coordinates: the centre of pixel (i, j) is at (i, j); the image spans [−0.5, W − 0.5] in x.
#pragma once

#include <optional>
#include <string>

#include "hmd/optics/frames.hpp"

namespace hmd::optics {

/// Brown–Conrady on normalised coordinates (x, y) = (X/Z, Y/Z), r² = x² + y²:
/// x_d = x (1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2x²), and y_d symmetrically.
struct Distortion {
  double k1 = 0.0, k2 = 0.0, k3 = 0.0, p1 = 0.0, p2 = 0.0;

  Vec2 apply(const Vec2& undistorted) const;
  /// Newton inversion of apply(); nullopt when it does not converge to 1e-15 (far outside the model's
  /// valid field).
  std::optional<Vec2> invert(const Vec2& distorted) const;
  Eigen::Matrix2d jacobian(const Vec2& undistorted) const;
};

struct Camera {
  int width = 640;            ///< px
  int height = 480;           ///< px
  double fx = 0.0, fy = 0.0;  ///< focal lengths, px
  double cx = 0.0, cy = 0.0;  ///< principal point, px
  Distortion distortion;

  /// Square pixels, principal point at the image centre, focal length from the diagonal field of view.
  static Camera from_diagonal_fov(int width, int height, double diagonal_fov_rad);
  /// Empty string when valid, else the rule broken ("fx must be > 0", ...).
  std::string validate() const;

  /// Whether an image position lies on the sensor, [−0.5, W − 0.5] × [−0.5, H − 0.5].
  bool contains(const Vec2& pixel) const {
    return pixel.x() >= -0.5 && pixel.x() <= width - 0.5 && pixel.y() >= -0.5 && pixel.y() <= height - 0.5;
  }
  /// Pixel of a point in the camera frame; nullopt behind the camera (Z ≤ 0). It may lie off the sensor.
  std::optional<Vec2> project(const Vec3& p_in_camera) const;
  /// Unit viewing direction (camera frame) of a pixel; nullopt when undistortion fails.
  std::optional<Vec3> unproject(const Vec2& pixel) const;
  /// The ray from the projection centre through a pixel, in the camera frame.
  std::optional<Ray> pixel_ray(const Vec2& pixel) const;
};

}  // namespace hmd::optics
