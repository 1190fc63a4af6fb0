// Test helper: an image ellipse from its parameters (for the tracking tests).
#pragma once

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

}  // namespace hmd::test
