#include "hmd/calib/pupil_eye_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <ceres/ceres.h>

#include "hmd/core/error.hpp"
#include "eye_residuals.hpp"

namespace hmd::calib {
namespace {

using optics::Vec3;

constexpr double kDeg = std::numbers::pi / 180.0;

/// The optical axis (HMD frame) at sim::Eye's Fick yaw and pitch (rad).
Vec3 axis_at(const double* angles) {
  return {std::cos(angles[1]) * std::sin(angles[0]), std::sin(angles[1]), -std::cos(angles[1]) * std::cos(angles[0])};
}

}  // namespace

std::string PupilEyeModelOptions::validate() const {
  if (window < 3) return "window must hold at least 3 frames";
  if (min_frames < 3 || min_frames > window) return "min_frames must be in [3, window]";
  if (refit_every < 1) return "refit_every must be at least 1 frame";
  if (!(min_spread_deg >= 0.0 && min_spread_deg < 90.0)) return "min_spread_deg must be in [0, 90)";
  if (!(prior_sigma_mm > 0.0) || !std::isfinite(prior_sigma_mm)) return "prior_sigma_mm must be > 0";
  if (!(huber_sigma > 0.0) || !std::isfinite(huber_sigma)) return "huber_sigma must be > 0";
  if (!(outlier_ratio > 1.0) || !std::isfinite(outlier_ratio)) return "outlier_ratio must be > 1";
  return {};
}

PupilEyeModel::PupilEyeModel(const ModelGazeSolver& solver, PupilEyeModelOptions options,
                             const std::optional<Vec3>& start_center_in_hmd)
    : solver_(solver),
      options_(options),
      start_(start_center_in_hmd.value_or(solver.headset().eye.center_in_hmd)),
      center_(start_),
      since_attempt_(options.refit_every - 1) {  // the first frame that can place the centre attempts
  if (const std::string why = options_.validate(); !why.empty()) throw InputError("pupil eye model: " + why);
}

double PupilEyeModel::spread_rad() const {
  double widest = 0.0;
  for (std::size_t i = 0; i < frames_.size(); ++i)
    for (std::size_t j = i + 1; j < frames_.size(); ++j) {
      const Vec3 a = axis_at(frames_[i].angles), b = axis_at(frames_[j].angles);
      widest = std::max(widest, std::atan2(a.cross(b).norm(), a.dot(b)));
    }
  return widest;
}

bool PupilEyeModel::refit() {
  const sim::Eye& eye = solver_.headset().eye;
  const detail::CorneaModel model{&solver_.cornea_refraction(), &solver_.cornea_reflection(),
                                  detail::shape_of(eye), eye.pupil_plane_z(), eye.torsion};
  double center[3] = {center_.x(), center_.y(), center_.z()};
  std::vector<Frame> fit(frames_.begin(), frames_.end());
  const auto solve = [&](const std::vector<bool>& use) {
    ceres::Problem problem;
    int added = 0;
    for (std::size_t i = 0; i < fit.size(); ++i) {
      if (!use[i]) continue;
      Frame& f = fit[i];
      for (const optics::Ray& ray : f.rays) {
        const detail::PupilResidual r{&model, ray, solver_.options().pupil_sigma_mm};
        double probe = 0.0;
        if (!r.evaluate(center, f.angles, &f.radius, &probe)) continue;  // misses the cornea at the start
        problem.AddResidualBlock(
            new ceres::NumericDiffCostFunction<detail::PupilResidual, ceres::FORWARD, 1, 3, 2, 1>(
                new detail::PupilResidual(r)),
            new ceres::HuberLoss(options_.huber_sigma), center, f.angles, &f.radius);
        ++added;
      }
    }
    if (added < 5 * options_.min_frames) return false;
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<detail::CenterPrior, 3, 3>(
                                 new detail::CenterPrior{start_, options_.prior_sigma_mm}),
                             nullptr, center);
    ceres::Solver::Summary summary;
    ceres::Solve(detail::quiet_solver(ceres::DENSE_SCHUR, 30, 1e-9), &problem, &summary);
    return summary.IsSolutionUsable();
  };
  std::vector<bool> use(fit.size(), true);
  if (!solve(use)) return false;
  // Frames whose contour the fitted eye explains far worse than the window's typical frame (a lid,
  // lashes or a glint on the pupil's edge bent the tracker's ellipse) are left out, and the
  // rest fitted again.
  std::vector<double> rms;
  for (const Frame& f : fit)
    rms.push_back(detail::pupil_rms_mm(model, f.rays, center, f.angles, f.radius, model.nominal)
                      .value_or(std::numeric_limits<double>::infinity()));
  std::vector<double> sorted = rms;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double cut = options_.outlier_ratio * sorted[sorted.size() / 2];
  int kept = 0;
  for (std::size_t i = 0; i < fit.size(); ++i) kept += (use[i] = rms[i] <= cut) ? 1 : 0;
  // Too few frames left to fit: too few to tell the window's outliers either; the fit of all stays,
  // as it does when the fit without the outliers fails.
  int left_out = 0;
  if (kept >= options_.min_frames && kept < static_cast<int>(fit.size())) {
    const std::vector<Frame> all = fit;
    const Vec3 all_center(center[0], center[1], center[2]);
    if (solve(use)) {
      left_out = static_cast<int>(fit.size()) - kept;
    } else {
      fit = all;
      for (int k = 0; k < 3; ++k) center[k] = all_center[k];
    }
  }
  const Vec3 fitted(center[0], center[1], center[2]);
  if (!fitted.allFinite() || (fitted - start_).norm() > solver_.options().max_center_shift_mm) return false;
  center_ = fitted;
  std::copy(fit.begin(), fit.end(), frames_.begin());
  ++refits_;
  outliers_ = left_out;
  refit_frames_ = static_cast<int>(fit.size()) - left_out;
  return true;
}

ModelGaze PupilEyeModel::track(const GazeObservation& observation) {
  const GazeObservation pupil_only{observation.pupil, {}};
  ModelGaze g = solver_.solve(pupil_only, center_, true);
  if (!g.solved) return g;
  Frame f{solver_.pupil_rays(observation.pupil), {g.yaw_deg * kDeg, g.pitch_deg * kDeg}, 0.5 * g.pupil_diameter_mm};
  frames_.push_back(std::move(f));
  if (static_cast<int>(frames_.size()) > options_.window) frames_.pop_front();
  // An attempt, whether it takes or not, waits refit_every frames for the next (a refused refit is
  // not retried every frame); the first comes as soon as the window can place the centre.
  ++since_attempt_;
  if (since_attempt_ >= options_.refit_every && static_cast<int>(frames_.size()) >= options_.min_frames &&
      spread_rad() >= options_.min_spread_deg * kDeg) {
    since_attempt_ = 0;
    if (refit())
      if (ModelGaze at = solver_.solve(pupil_only, center_, true); at.solved) g = std::move(at);
  }
  g.window_frames = refits_ > 0 ? refit_frames_ : 0;
  return g;
}

}  // namespace hmd::calib
