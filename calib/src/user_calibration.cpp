#include "hmd/calib/user_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>

#include <ceres/ceres.h>

#include "eye_residuals.hpp"
#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"

namespace hmd::calib {
namespace {

using detail::CorneaModel;
using detail::EyeShape;
using detail::kMissResidual;
using optics::Ray;
using optics::Vec2;
using optics::Vec3;

constexpr double kDeg = std::numbers::pi / 180.0;

/// The parameters every frame shares: where the eye sits, kappa (rad), the anterior cornea and the
/// apex distance (mm).
struct UserBlocks {
  double center[3];
  double kappa[2];
  double cornea_radius, cornea_conic, apex_distance;
  EyeShape shape() const { return EyeShape{cornea_radius, cornea_conic, apex_distance}; }
};

/// One fixation frame in the fit: its traced-back rays, its pose and pupil, its target.
struct Frame {
  std::size_t index = 0;  ///< in the given fixations
  std::vector<Ray> pupil_rays;
  std::vector<std::optional<Ray>> glint_rays;  ///< one an observed glint
  std::vector<std::pair<std::size_t, int>> matched;  ///< (glint, LED)
  double angles[2] = {0.0, 0.0};
  double pupil_radius = 2.0;
  Vec2 target_px = Vec2::Zero();
  double px_per_deg = 1.0;  ///< the display's scale round the target, seen from the eye
};

struct PupilCost {
  const CorneaModel* model;
  Ray ray;
  double sigma_mm;
  bool operator()(const double* center, const double* angles, const double* radius, const double* cornea_radius,
                  const double* conic, const double* apex, double* r) const {
    if (!detail::pupil_residual(*model, ray, sigma_mm, center, angles, radius[0],
                                EyeShape{cornea_radius[0], conic[0], apex[0]}, r))
      r[0] = kMissResidual;
    return true;
  }
};

struct GlintCost {
  const CorneaModel* model;
  Ray ray;
  Vec3 led;
  double sigma_rad;
  bool operator()(const double* center, const double* angles, const double* cornea_radius, const double* conic,
                  const double* apex, double* r) const {
    if (!detail::glint_residual(*model, ray, led, sigma_rad, center, angles,
                                EyeShape{cornea_radius[0], conic[0], apex[0]}, r))
      std::fill(r, r + 3, kMissResidual);
    return true;
  }
};

/// Where the visual axis of an eye at a pose, with these kappa, cornea radius and apex distance,
/// meets the display (display_point from the anterior cornea's centre, as the table's samples).
std::optional<Vec2> fixation_point(const sim::Scene& headset, const double* center, const double* angles,
                                   const double* kappa, double cornea_radius, double apex_distance,
                                   double wavelength_nm) {
  const sim::Eye& eye = headset.eye;
  const optics::Pose hmd_from_eye =
      sim::Eye::hmd_from_eye_at(Vec3(center[0], center[1], center[2]), angles[0], angles[1], eye.torsion);
  const Vec3 cornea_center =
      hmd_from_eye * (sim::Eye::eye_from_system_at(apex_distance) * Vec3(0.0, 0.0, cornea_radius));
  const Vec3 axis = hmd_from_eye.linear() * sim::Eye::visual_axis_in_eye(eye.side, kappa[0], kappa[1]);
  std::string why;
  return display_point(headset, cornea_center, axis, wavelength_nm, why);
}

/// A fixation: the visual axis must reach the target (2 values, in σ of `sigma_px`).
struct FixationCost {
  const sim::Scene* headset;
  Vec2 target_px;
  double sigma_px, wavelength_nm;
  bool operator()(const double* center, const double* angles, const double* kappa, const double* cornea_radius,
                  const double* apex, double* r) const {
    const std::optional<Vec2> p =
        fixation_point(*headset, center, angles, kappa, cornea_radius[0], apex[0], wavelength_nm);
    if (!p) {
      r[0] = r[1] = kMissResidual;
      return true;
    }
    r[0] = (p->x() - target_px.x()) / sigma_px;
    r[1] = (p->y() - target_px.y()) / sigma_px;
    return true;
  }
};

/// A weak pull of a block of N values towards the population's typical ones (in σ).
template <int N>
struct PriorCost {
  double mean[N], sigma[N];
  template <typename T>
  bool operator()(const T* x, T* r) const {
    for (int k = 0; k < N; ++k) r[k] = (x[k] - mean[k]) / sigma[k];
    return true;
  }
};

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

std::vector<Vec2> fixation_targets(const sim::Scene& headset, int count, double spread_deg, double wavelength_nm) {
  const int k = static_cast<int>(std::lround(std::sqrt(count)));
  if (count != 5 && (k * k != count || k < 2 || k > 5))
    throw ParameterError("targets", "give 5 (the centre and the corners) or a square from 4 to 25, not " +
                                        std::to_string(count));
  if (!(spread_deg > 0.0 && spread_deg <= 30.0)) throw ParameterError("spread_deg", "must lie within (0, 30]");
  const sim::Eye& eye = headset.eye;
  const double kappa[2] = {eye.kappa_horizontal, eye.kappa_vertical};
  const EyeShape shape = detail::shape_of(eye);
  const int n = count == 5 ? 3 : k;
  std::vector<Vec2> out;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      if (count == 5 && (i == 1) != (j == 1)) continue;  // the edges' middles
      const double angles[2] = {(-1.0 + 2.0 * i / (n - 1)) * spread_deg * kDeg,
                                (1.0 - 2.0 * j / (n - 1)) * spread_deg * kDeg};
      const std::optional<Vec2> p = fixation_point(headset, eye.center_in_hmd.data(), angles, kappa,
                                                   shape.cornea_radius, shape.apex_distance, wavelength_nm);
      if (!p)
        throw InputError("the fixation target at yaw " + core::format_number(angles[0] / kDeg) + "°, pitch " +
                         core::format_number(angles[1] / kDeg) + "° is not on the display (try a smaller spread)");
      out.push_back(*p);
    }
  return out;
}

std::string UserCalibrationOptions::validate() const {
  if (const std::string why = model.validate(); !why.empty()) return why;
  for (const auto& [name, v] :
       {std::pair<const char*, double>{"fixation_sigma_deg", fixation_sigma_deg},
        {"prior_kappa_horizontal_deg", prior_kappa_horizontal_deg}, {"prior_kappa_vertical_deg", prior_kappa_vertical_deg},
        {"prior_cornea_radius_mm", prior_cornea_radius_mm}, {"prior_cornea_conic", prior_cornea_conic},
        {"prior_apex_distance_mm", prior_apex_distance_mm}})
    if (!(v > 0.0) || !std::isfinite(v)) return std::string(name) + " must be > 0";
  if (min_frames < 2) return "min_frames must be at least 2";
  return {};
}

UserCalibration calibrate_user(const sim::Scene& headset_scene, const std::vector<Fixation>& fixations,
                               const UserCalibrationOptions& options) {
  if (const std::string why = options.validate(); !why.empty()) throw InputError("user calibration: " + why);
  const ModelGazeSolver solver(headset_scene, options.model);
  const sim::Scene& headset = solver.headset();
  const sim::UserEye start = sim::user_of(headset.eye);
  const EyeShape nominal = detail::shape_of(headset.eye);
  const CorneaModel model{&solver.cornea_refraction(), &solver.cornea_reflection(), nominal,
                          headset.eye.pupil_plane_z(), headset.eye.torsion};
  const double wavelength = options.model.display_wavelength_nm;
  const std::vector<Vec3>& leds = solver.leds_in_hmd();

  UserCalibration out;
  out.fixations.resize(fixations.size());
  // Each frame alone with the headset's eye: the start of its pose and its glints' LEDs.
  std::vector<Frame> frames;
  std::vector<double> cx, cy, cz;
  for (std::size_t i = 0; i < fixations.size(); ++i) {
    FixationFit& fit = out.fixations[i];
    const Fixation& f = fixations[i];
    const ModelGaze g = solver.solve(f.observation);
    if (!g.solved) {
      fit.why = g.why;
      continue;
    }
    Frame fr;
    fr.index = i;
    fr.target_px = f.target_px;
    fr.angles[0] = g.yaw_deg * kDeg;
    fr.angles[1] = g.pitch_deg * kDeg;
    fr.pupil_radius = 0.5 * g.pupil_diameter_mm;
    const double kappa[2] = {start.kappa_horizontal_deg * kDeg, start.kappa_vertical_deg * kDeg};
    const double* c = g.eye_center_in_hmd.data();
    const std::optional<Vec2> at = fixation_point(headset, c, fr.angles, kappa, nominal.cornea_radius,
                                                  nominal.apex_distance, wavelength);
    // The display's scale: the visual axis turned by 0.5° in yaw and in pitch.
    double turned[2] = {fr.angles[0] + 0.5 * kDeg, fr.angles[1]};
    const std::optional<Vec2> yawed =
        fixation_point(headset, c, turned, kappa, nominal.cornea_radius, nominal.apex_distance, wavelength);
    turned[0] = fr.angles[0];
    turned[1] = fr.angles[1] + 0.5 * kDeg;
    const std::optional<Vec2> pitched =
        fixation_point(headset, c, turned, kappa, nominal.cornea_radius, nominal.apex_distance, wavelength);
    if (!at || !yawed || !pitched) {
      fit.why = "the frame's visual axis (headset eye) does not reach the display through the lens";
      continue;
    }
    fr.px_per_deg = ((*yawed - *at).norm() + (*pitched - *at).norm()) / (2.0 * 0.5);
    fit.before_px = g.display_px;
    fit.before_deg = g.display_px ? (*g.display_px - f.target_px).norm() / fr.px_per_deg : 0.0;
    for (int k = 0; k < options.model.pupil_points; ++k)
      if (const auto ray =
              solver.eye_side_ray(f.observation.pupil.point_at(2.0 * std::numbers::pi * k / options.model.pupil_points)))
        fr.pupil_rays.push_back(*ray);
    for (std::size_t k = 0; k < f.observation.glints_px.size(); ++k) {
      fr.glint_rays.push_back(solver.eye_side_ray(f.observation.glints_px[k]));
      if (g.glint_led[k] >= 0 && fr.glint_rays.back()) fr.matched.emplace_back(k, g.glint_led[k]);
    }
    std::sort(fr.matched.begin(), fr.matched.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
    if (g.center_from_glints) {
      cx.push_back(g.eye_center_in_hmd.x());
      cy.push_back(g.eye_center_in_hmd.y());
      cz.push_back(g.eye_center_in_hmd.z());
    }
    frames.push_back(std::move(fr));
  }
  if (static_cast<int>(frames.size()) < options.min_frames)
    throw InputError("user calibration: " + std::to_string(frames.size()) + " of " +
                     std::to_string(fixations.size()) + " fixation frames gave a gaze; at least " +
                     std::to_string(options.min_frames) + " are needed");

  UserBlocks b{};
  const Vec3 c0 = cx.empty() ? start.eye_center_in_hmd : Vec3(median(cx), median(cy), median(cz));
  for (int k = 0; k < 3; ++k) b.center[k] = c0[k];
  b.kappa[0] = start.kappa_horizontal_deg * kDeg;
  b.kappa[1] = start.kappa_vertical_deg * kDeg;
  b.cornea_radius = start.cornea_radius_mm;
  b.cornea_conic = start.cornea_conic;
  b.apex_distance = start.apex_distance_mm;

  // All frames at once; then the glints matched again with the fitted eye, until the matching holds.
  std::unique_ptr<ceres::Problem> joint;
  const auto build = [&] {
    joint = std::make_unique<ceres::Problem>();
    ceres::Problem& problem = *joint;
    const double sigma_rad = options.model.glint_sigma_deg * kDeg;
    for (Frame& fr : frames) {
      for (const Ray& ray : fr.pupil_rays)
        problem.AddResidualBlock(
            new ceres::NumericDiffCostFunction<PupilCost, ceres::FORWARD, 1, 3, 2, 1, 1, 1, 1>(
                new PupilCost{&model, ray, options.model.pupil_sigma_mm}),
            nullptr, {b.center, fr.angles, &fr.pupil_radius, &b.cornea_radius, &b.cornea_conic, &b.apex_distance});
      for (const auto& [g, led] : fr.matched)
        problem.AddResidualBlock(new ceres::NumericDiffCostFunction<GlintCost, ceres::FORWARD, 3, 3, 2, 1, 1, 1>(
                                     new GlintCost{&model, *fr.glint_rays[g], leds[static_cast<std::size_t>(led)],
                                                   sigma_rad}),
                                 new ceres::HuberLoss(3.0),
                                 {b.center, fr.angles, &b.cornea_radius, &b.cornea_conic, &b.apex_distance});
      problem.AddResidualBlock(new ceres::NumericDiffCostFunction<FixationCost, ceres::FORWARD, 2, 3, 2, 2, 1, 1>(
                                   new FixationCost{&headset, fr.target_px,
                                                    options.fixation_sigma_deg * fr.px_per_deg, wavelength}),
                               new ceres::HuberLoss(3.0), {b.center, fr.angles, b.kappa, &b.cornea_radius, &b.apex_distance});
    }
    const auto prior = [&](double* x, double mean, double sigma) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost<1>, 1, 1>(new PriorCost<1>{{mean}, {sigma}}),
                               nullptr, x);
    };
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost<2>, 2, 2>(new PriorCost<2>{
                                 {start.kappa_horizontal_deg * kDeg, start.kappa_vertical_deg * kDeg},
                                 {options.prior_kappa_horizontal_deg * kDeg, options.prior_kappa_vertical_deg * kDeg}}),
                             nullptr, b.kappa);
    prior(&b.cornea_radius, start.cornea_radius_mm, options.prior_cornea_radius_mm);
    prior(&b.apex_distance, start.apex_distance_mm, options.prior_apex_distance_mm);
    if (options.fit_conic)
      prior(&b.cornea_conic, start.cornea_conic, options.prior_cornea_conic);
    else
      problem.SetParameterBlockConstant(&b.cornea_conic);
  };
  const ceres::Solver::Options so = detail::quiet_solver(ceres::DENSE_QR, 100, 1e-12);
  for (int round = 0; round < 4; ++round) {
    build();
    ceres::Solver::Summary summary;
    ceres::Solve(so, joint.get(), &summary);
    out.iterations += static_cast<int>(summary.iterations.size());
    if (!summary.IsSolutionUsable()) throw InputError("user calibration: the fit failed: " + summary.message);
    bool changed = false;
    for (Frame& fr : frames) {
      const std::vector<std::pair<std::size_t, int>> matched = detail::match_glints(
          model, fr.glint_rays, leds, b.center, fr.angles, b.shape(), options.model.match_deg * kDeg);
      if (matched != fr.matched) changed = true;
      fr.matched = matched;
    }
    if (!changed) break;
  }

  // The 1σ of the shared parameters from the fit's covariance (its residuals are in σ).
  sim::UserEye& u = out.user;
  u.side = headset.eye.side;
  u.kappa_horizontal_deg = b.kappa[0] / kDeg;
  u.kappa_vertical_deg = b.kappa[1] / kDeg;
  u.cornea_radius_mm = b.cornea_radius;
  u.cornea_conic = b.cornea_conic;
  u.apex_distance_mm = b.apex_distance;
  u.eye_center_in_hmd = Vec3(b.center[0], b.center[1], b.center[2]);
  {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance covariance(co);
    std::vector<const double*> blocks = {b.center, b.kappa, &b.cornea_radius, &b.apex_distance};
    if (options.fit_conic) blocks.push_back(&b.cornea_conic);
    std::vector<std::pair<const double*, const double*>> pairs;
    for (const double* p : blocks) pairs.emplace_back(p, p);
    if (covariance.Compute(pairs, joint.get())) {
      double c3[9], c2[4], c1 = 0.0;
      covariance.GetCovarianceBlock(b.center, b.center, c3);
      for (int k = 0; k < 3; ++k) u.sigma.eye_center_mm[k] = std::sqrt(std::max(0.0, c3[4 * k]));
      covariance.GetCovarianceBlock(b.kappa, b.kappa, c2);
      u.sigma.kappa_horizontal_deg = std::sqrt(std::max(0.0, c2[0])) / kDeg;
      u.sigma.kappa_vertical_deg = std::sqrt(std::max(0.0, c2[3])) / kDeg;
      covariance.GetCovarianceBlock(&b.cornea_radius, &b.cornea_radius, &c1);
      u.sigma.cornea_radius_mm = std::sqrt(std::max(0.0, c1));
      covariance.GetCovarianceBlock(&b.apex_distance, &b.apex_distance, &c1);
      u.sigma.apex_distance_mm = std::sqrt(std::max(0.0, c1));
      if (options.fit_conic) {
        covariance.GetCovarianceBlock(&b.cornea_conic, &b.cornea_conic, &c1);
        u.sigma.cornea_conic = std::sqrt(std::max(0.0, c1));
      }
    }
  }

  // Each frame at the fit: where its visual axis lands, its residuals.
  double sum = 0.0;
  for (Frame& fr : frames) {
    FixationFit& fit = out.fixations[fr.index];
    fit.used = true;
    fit.after_px = fixation_point(headset, b.center, fr.angles, b.kappa, b.cornea_radius, b.apex_distance, wavelength);
    fit.after_deg = fit.after_px ? (*fit.after_px - fr.target_px).norm() / fr.px_per_deg : 0.0;
    sum += fit.after_deg * fit.after_deg;
    fit.glints_used = static_cast<int>(fr.matched.size());
    fit.pupil_diameter_mm = 2.0 * fr.pupil_radius;
    double g2 = 0.0;
    for (const auto& [g, led] : fr.matched)
      g2 += std::pow(detail::nearest_led(model, *fr.glint_rays[g], leds, b.center, fr.angles, b.shape()).second, 2);
    fit.glint_rms_deg = fr.matched.empty() ? 0.0 : std::sqrt(g2 / static_cast<double>(fr.matched.size())) / kDeg;
    fit.pupil_rms_mm =
        detail::pupil_rms_mm(model, fr.pupil_rays, b.center, fr.angles, fr.pupil_radius, b.shape()).value_or(0.0);
  }
  out.frames_used = static_cast<int>(frames.size());
  out.fixation_rms_deg = std::sqrt(sum / static_cast<double>(frames.size()));
  return out;
}

}  // namespace hmd::calib
