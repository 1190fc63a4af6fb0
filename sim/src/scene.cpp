#include "hmd/sim/scene.hpp"

#include <cmath>
#include <numbers>

namespace hmd::sim {
namespace {

Eigen::Matrix3d rot(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

}  // namespace

Pose Eye::hmd_from_eye() const {
  return hmd_from_eye_at(center_in_hmd, yaw, pitch, torsion);
}

Pose Eye::hmd_from_eye_at(const Vec3& center_in_hmd, double yaw, double pitch, double torsion) {
  // At rest the eye looks along −z of the HMD (towards the display) with +y up: eye axes
  // x_E = −x_H, y_E = y_H, z_E = −z_H. Gaze is a Fick rotation in the HMD frame: yaw about +y
  // (positive to the wearer's right, +x), then pitch about the turned x axis (positive up), then
  // torsion about the line of sight.
  const Eigen::Matrix3d rest = rot(Vec3::UnitY(), std::numbers::pi);
  const Eigen::Matrix3d gaze =
      rot(Vec3::UnitY(), -yaw) * rot(Vec3::UnitX(), pitch) * rot(-Vec3::UnitZ(), torsion);
  Pose pose = Pose::Identity();
  pose.linear() = gaze * rest;
  pose.translation() = center_in_hmd;
  return pose;
}

Pose Eye::hmd_from_orbit() const {
  Pose pose = Pose::Identity();
  pose.linear() = rot(Vec3::UnitY(), std::numbers::pi);
  pose.translation() = center_in_hmd;
  return pose;
}

Pose Eye::eye_from_system() const {
  return eye_from_system_at(apex_distance);
}

Pose Eye::eye_from_system_at(double apex_distance) {
  // The system's +z runs into the eye (−z_E); its +y stays up: a half turn about y.
  Pose pose = Pose::Identity();
  pose.linear() = rot(Vec3::UnitY(), std::numbers::pi);
  pose.translation() = Vec3(0.0, 0.0, apex_distance);
  return pose;
}

std::optional<double> Eye::sclera_junction_radius() const {
  // f(r) = |anterior-cornea point at r − rotation centre|² − R²: positive at the apex (it lies
  // outside the eyeball sphere), negative once the cornea dips inside it. Bisection.
  const optics::Shape& cornea = optics.surfaces.front().surface.shape;
  const auto f = [&](double r) {
    const double z = apex_distance - optics::sag(cornea, r * r);
    return z * z + r * r - eyeball_radius * eyeball_radius;
  };
  if (!(f(0.0) > 0.0)) return std::nullopt;
  double hi = std::min(optics::sag_domain_radius(cornea) * (1.0 - 1e-12), eyeball_radius);
  if (!(f(hi) < 0.0)) return std::nullopt;
  double lo = 0.0;
  for (int i = 0; i < 200 && hi - lo > 1e-13; ++i) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) > 0.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double Eye::clear_cornea_radius() const {
  const std::optional<double> junction = sclera_junction_radius();
  return junction ? std::min(iris_radius, *junction) : iris_radius;
}

double Eye::iris_root_radius() const {
  const optics::Shape& posterior = optics.surfaces[1].surface.shape;
  double root = optics::aperture_outer_radius(optics.surfaces[1].surface.aperture);
  const double t_cornea = optics.vertex_z(1), z_stop = pupil_plane_z();
  if (t_cornea + optics::sag(posterior, root * root) > z_stop) {
    double lo = 0.0, hi = root;  // bisection on the posterior surface's depth
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      (t_cornea + optics::sag(posterior, mid * mid) > z_stop ? hi : lo) = mid;
    }
    root = lo;
  }
  return root;
}

Vec3 Eye::optical_axis_in_hmd() const {
  return hmd_from_eye().linear() * Vec3::UnitZ();
}

Vec3 Eye::visual_axis_in_hmd() const {
  return hmd_from_eye().linear() * visual_axis_in_eye(side, kappa_horizontal, kappa_vertical);
}

Vec3 Eye::visual_axis_in_eye(const std::string& side, double kappa_horizontal, double kappa_vertical) {
  // Kappa turns the visual axis nasally and upwards from the optical axis. Nasal is +x_E for the
  // right eye (x_E = −x_H at rest) and −x_E for the left.
  const double nasal = side == "left" ? -1.0 : 1.0;
  return rot(Vec3::UnitY(), nasal * kappa_horizontal) * rot(-Vec3::UnitX(), kappa_vertical) * Vec3::UnitZ();
}

double Eye::pupil_plane_z() const {
  const int stop = optics.stop_index();
  return optics.vertex_z(stop < 0 ? 0 : static_cast<size_t>(stop));
}

double LedProfile::exponent() const {
  return std::log(0.5) / std::log(std::cos(half_angle));
}

double LedProfile::intensity(double cos_theta) const {
  return cos_theta > 0.0 ? radiant_intensity_w_sr * std::pow(cos_theta, exponent()) : 0.0;
}

double Display::emitted(const Vec3& p, double wavelength_nm) const {
  if (!on || wavelength_nm < band_lo_nm || wavelength_nm > band_hi_nm) return 0.0;
  const double u = p.x() / width + 0.5, v = 0.5 - p.y() / height;  // 0…1 across, down
  if (u < 0.0 || u > 1.0 || v < 0.0 || v > 1.0) return 0.0;
  if (pattern == "checkerboard") {
    const int i = std::min(static_cast<int>(u * checker_columns), checker_columns - 1);
    const int j = std::min(static_cast<int>(v * checker_rows), checker_rows - 1);
    return (i + j) % 2 == 0 ? radiance_w_m2_sr : 0.0;
  }
  return radiance_w_m2_sr;
}

Vec3 LedRing::led_position_in_hmd(int index) const {
  const double phi = first_led_angle + 2.0 * std::numbers::pi * index / count;
  return hmd_from_ring * Vec3(radius * std::cos(phi), radius * std::sin(phi), 0.0);
}

Pose look_at(const Vec3& position, const Vec3& target, const Vec3& up) {
  const Vec3 z = (target - position).normalized();
  const Vec3 x = z.cross(up).normalized();  // image right
  const Vec3 y = z.cross(x);                // image down
  Pose pose = Pose::Identity();
  pose.linear().col(0) = x;
  pose.linear().col(1) = y;
  pose.linear().col(2) = z;
  pose.translation() = position;
  return pose;
}

std::optional<SpectacleLens> Scene::spectacle_lens() const {
  if (!eye.spectacles) return std::nullopt;
  return design_spectacle_lens(*eye.spectacles, eye.center_in_hmd, eye.apex_distance, wavelength_nm);
}

}  // namespace hmd::sim
