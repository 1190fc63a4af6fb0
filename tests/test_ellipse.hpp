// Test helper: an image ellipse from its parameters (for the tracking tests).
#pragma once

#include <cmath>
#include <utility>

#include <Eigen/Eigenvalues>

#include "hmd/optics/ellipse.hpp"

namespace hmd::test {

/// An ellipse from its centre, semi-axes (px) and the major axis's angle in degrees.
inline optics::Ellipse ellipse(double x, double y, double a, double b, double angle_deg) {
  optics::Ellipse e;
  e.center = optics::Vec2(x, y);
  e.semi_major = a;
  e.semi_minor = b;
  e.angle = angle_deg * 3.14159265358979323846 / 180.0;
  return e;
}

/// The axis ratio b/a and major-axis angle (rad) of a unit-determinant shape matrix.
inline std::pair<double, double> ratio_and_angle(const Eigen::Matrix2d& m) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(m);
  const Eigen::Vector2d major = eig.eigenvectors().col(0);
  return {std::sqrt(eig.eigenvalues().x() / eig.eigenvalues().y()), std::atan2(major.y(), major.x())};
}

}  // namespace hmd::test
