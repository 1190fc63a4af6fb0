// The residuals of an eye's pose seen through the headset (model_gaze.cpp, user_calibration.cpp,
// pupil_eye_model.cpp):
// a glint's back-traced ray reflected off the anterior cornea must point at its LED, a pupil point's
// ray refracted by the cornea must meet the pupil plane on the pupil's rim. The eye's shape (the
// anterior cornea's radius and conic, the rotation centre's distance from the apex) is an argument:
// held at the headset eye's by the per-frame solver and the pupil eye model, fitted by the user
// calibration.
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <utility>
#include <vector>

#include <ceres/ceres.h>

#include "hmd/optics/chain.hpp"
#include "hmd/sim/scene.hpp"
#include "hmd/sim/user_eye.hpp"

namespace hmd::calib::detail {

/// The solvers' Levenberg–Marquardt settings: `linear` solver, at most `iterations`, the function
/// and parameter tolerances both `tolerance`, no output.
inline ceres::Solver::Options quiet_solver(ceres::LinearSolverType linear, int iterations, double tolerance) {
  ceres::Solver::Options o;
  o.linear_solver_type = linear;
  o.max_num_iterations = iterations;
  o.function_tolerance = tolerance;
  o.parameter_tolerance = tolerance;
  o.logging_type = ceres::SILENT;
  return o;
}

/// The user's eye as the residuals see it (mm, dimensionless conic k).
struct EyeShape {
  double cornea_radius = 7.8;   ///< anterior cornea's vertex radius
  double cornea_conic = 0.0;    ///< its conic constant
  double apex_distance = 13.5;  ///< rotation centre to corneal apex
};

/// A scene eye's shape.
inline EyeShape shape_of(const sim::Eye& eye) {
  const sim::UserEye u = sim::user_of(eye);
  return EyeShape{u.cornea_radius_mm, u.cornea_conic, u.apex_distance_mm};
}

/// The eye's system frame (apex at 0, +z into the eye) in the HMD frame: the eye centred at
/// `center` (mm) and turned by `angles` (yaw, pitch, rad; torsion as given), as sim::Eye places it.
inline optics::Pose hmd_from_system(const double* center, const double* angles, double torsion,
                                    double apex_distance) {
  return sim::Eye::hmd_from_eye_at(optics::Vec3(center[0], center[1], center[2]), angles[0], angles[1], torsion) *
         sim::Eye::eye_from_system_at(apex_distance);
}

/// The cornea in the eye's system frame, without its rim (a ray near the limbus stays defined while
/// a solver's difference steps move the pose): its anterior surface alone for glints, both
/// surfaces for the pupil's rays (none when the refraction is left out), and the pupil plane.
struct CorneaModel {
  const optics::Chain* refract = nullptr;
  const optics::Chain* reflect = nullptr;
  EyeShape nominal;  ///< the shape the chains were built with
  double pupil_plane_z = 0.0;
  double torsion = 0.0;  ///< rad

  /// Traces `ray_in_system` through `chain` with its anterior surface given `shape`'s radius and
  /// conic (the chain as built when they are the nominal ones).
  optics::ChainTrace trace(const optics::Chain& chain, const optics::Ray& ray_in_system, const EyeShape& shape) const {
    if (chain.empty() || (shape.cornea_radius == nominal.cornea_radius && shape.cornea_conic == nominal.cornea_conic))
      return optics::trace_chain(chain, ray_in_system);
    optics::Chain c = chain;
    c.front().surface.shape = optics::Conic{1.0 / shape.cornea_radius, shape.cornea_conic};
    return optics::trace_chain(c, ray_in_system);
  }
};

/// A residual of a ray that misses the cornea at the pose tried (its trace fails), in σ: a wall the
/// solver steps back from. Ceres stops at a residual that fails to evaluate once its difference
/// steps cross the cornea's edge; a finite wall lets it shorten the step instead.
inline constexpr double kMissResidual = 10.0;

/// The glint residual (3 values, in σ of `sigma_rad`): the reflected ray's direction against the
/// direction to the LED. False when the ray misses the cornea.
inline bool glint_residual(const CorneaModel& model, const optics::Ray& ray_in_hmd, const optics::Vec3& led_in_hmd,
                           double sigma_rad, const double* center, const double* angles, const EyeShape& shape,
                           double* r) {
  const optics::Pose system_from_hmd = hmd_from_system(center, angles, model.torsion, shape.apex_distance).inverse();
  const optics::ChainTrace t = model.trace(*model.reflect, optics::transform(system_from_hmd, ray_in_hmd), shape);
  if (t.status != optics::TraceStatus::kOk) return false;
  const optics::Vec3 to_led = (system_from_hmd * led_in_hmd - t.ray.origin).normalized();
  for (int k = 0; k < 3; ++k) r[k] = (to_led[k] - t.ray.direction[k]) / sigma_rad;
  return true;
}

/// The pupil residual (1 value, in σ of `sigma_mm`): the refracted ray's distance from the pupil's
/// centre in the pupil plane, less the pupil radius. False when the ray misses the cornea.
inline bool pupil_residual(const CorneaModel& model, const optics::Ray& ray_in_hmd, double sigma_mm,
                           const double* center, const double* angles, double pupil_radius, const EyeShape& shape,
                           double* r) {
  const optics::Pose system_from_hmd = hmd_from_system(center, angles, model.torsion, shape.apex_distance).inverse();
  const optics::ChainTrace t = model.trace(*model.refract, optics::transform(system_from_hmd, ray_in_hmd), shape);
  if (t.status != optics::TraceStatus::kOk || !(t.ray.direction.z() > 0.0)) return false;
  const optics::Vec3 p = t.ray.at((model.pupil_plane_z - t.ray.origin.z()) / t.ray.direction.z());
  r[0] = (std::hypot(p.x(), p.y()) - pupil_radius) / sigma_mm;
  return true;
}

/// The rms (mm) of the pupil residuals of `rays` at a pose and shape; nullopt when none meets the
/// cornea.
inline std::optional<double> pupil_rms_mm(const CorneaModel& model, const std::vector<optics::Ray>& rays,
                                          const double* center, const double* angles, double pupil_radius,
                                          const EyeShape& shape) {
  double sum = 0.0;
  int n = 0;
  for (const optics::Ray& ray : rays) {
    double e = 0.0;
    if (pupil_residual(model, ray, 1.0, center, angles, pupil_radius, shape, &e)) {
      sum += e * e;
      ++n;
    }
  }
  if (n == 0) return std::nullopt;
  return std::sqrt(sum / n);
}

/// A pupil point's Ceres cost at the model's own shape (blocks: centre 3, angles 2, radius 1): the
/// wall kMissResidual where the ray misses the cornea.
struct PupilResidual {
  const CorneaModel* model;
  optics::Ray ray_in_hmd;
  double sigma_mm;
  bool evaluate(const double* center, const double* angles, const double* radius, double* r) const {
    return pupil_residual(*model, ray_in_hmd, sigma_mm, center, angles, radius[0], model->nominal, r);
  }
  bool operator()(const double* center, const double* angles, const double* radius, double* r) const {
    if (!evaluate(center, angles, radius, r)) r[0] = kMissResidual;
    return true;
  }
};

/// A pull of the eye's centre towards a prior (3 values, in σ of `sigma_mm`).
struct CenterPrior {
  optics::Vec3 prior;
  double sigma_mm;
  template <typename T>
  bool operator()(const T* center, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = (center[k] - prior[k]) / sigma_mm;
    return true;
  }
};

/// The LED a glint's ray points at after reflection off the cornea at a pose, and the angle (rad)
/// between the reflected ray and the direction to it; {−1, 0} when the ray misses the cornea.
inline std::pair<int, double> nearest_led(const CorneaModel& model, const optics::Ray& ray_in_hmd,
                                          const std::vector<optics::Vec3>& leds_in_hmd, const double* center,
                                          const double* angles, const EyeShape& shape) {
  const optics::Pose system_from_hmd = hmd_from_system(center, angles, model.torsion, shape.apex_distance).inverse();
  const optics::ChainTrace t = model.trace(*model.reflect, optics::transform(system_from_hmd, ray_in_hmd), shape);
  if (t.status != optics::TraceStatus::kOk) return {-1, 0.0};
  int best = -1;
  double best_angle = std::numbers::pi;
  for (std::size_t j = 0; j < leds_in_hmd.size(); ++j) {
    const optics::Vec3 to_led = (system_from_hmd * leds_in_hmd[j] - t.ray.origin).normalized();
    const double a = std::acos(std::clamp(to_led.dot(t.ray.direction), -1.0, 1.0));
    if (a < best_angle) {
      best_angle = a;
      best = static_cast<int>(j);
    }
  }
  return {best, best_angle};
}

/// Glints to LEDs at a pose: each glint to the LED its reflected ray points nearest, if within
/// `match_rad`; one glint an LED (the closer one). (glint, LED) pairs in LED order.
inline std::vector<std::pair<std::size_t, int>> match_glints(const CorneaModel& model,
                                                             const std::vector<std::optional<optics::Ray>>& glint_rays,
                                                             const std::vector<optics::Vec3>& leds_in_hmd,
                                                             const double* center, const double* angles,
                                                             const EyeShape& shape, double match_rad) {
  std::vector<double> best_angle(leds_in_hmd.size(), match_rad);
  std::vector<int> owner(leds_in_hmd.size(), -1);
  for (std::size_t g = 0; g < glint_rays.size(); ++g) {
    if (!glint_rays[g]) continue;
    const auto [led, angle] = nearest_led(model, *glint_rays[g], leds_in_hmd, center, angles, shape);
    if (led < 0 || angle >= best_angle[static_cast<std::size_t>(led)]) continue;
    best_angle[static_cast<std::size_t>(led)] = angle;
    owner[static_cast<std::size_t>(led)] = static_cast<int>(g);
  }
  std::vector<std::pair<std::size_t, int>> matched;
  for (std::size_t j = 0; j < owner.size(); ++j)
    if (owner[j] >= 0) matched.emplace_back(static_cast<std::size_t>(owner[j]), static_cast<int>(j));
  return matched;
}

}  // namespace hmd::calib::detail
