#include "hmd/calib/model_gaze.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <ceres/ceres.h>

#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/core/error.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/tracking/glints.hpp"
#include "eye_residuals.hpp"

namespace hmd::calib {
namespace {

using optics::Pose;
using optics::Ray;
using optics::Vec2;
using optics::Vec3;

constexpr double kDeg = std::numbers::pi / 180.0;

/// The pose being solved: the rotation centre (mm) and the optical axis's yaw, pitch (rad).
struct EyePose {
  double center[3];
  double angles[2];
};

using detail::CorneaModel;
using detail::kMissResidual;

/// A glint of the frame (detail::glint_residual at the headset eye's shape).
struct GlintResidual {
  const CorneaModel* model;
  Ray ray_in_hmd;
  Vec3 led_in_hmd;
  double sigma_rad;
  bool evaluate(const double* center, const double* angles, double* r) const {
    return detail::glint_residual(*model, ray_in_hmd, led_in_hmd, sigma_rad, center, angles, model->nominal, r);
  }
  bool operator()(const double* center, const double* angles, double* r) const {
    if (!evaluate(center, angles, r)) std::fill(r, r + 3, kMissResidual);
    return true;
  }
};

using detail::PupilResidual;

/// How far the first estimate's centre may stray from the prior (1σ, mm): a headset's slip.
constexpr double kPriorMm = 1.5;
using detail::CenterPrior;

/// Yaw and pitch (rad, sim::Eye's Fick angles) of an optical axis in the HMD frame: the axis is
/// (cos p sin y, sin p, −cos p cos y).
void angles_of_axis(const Vec3& axis, double* angles) {
  angles[0] = std::atan2(axis.x(), -axis.z());
  angles[1] = std::asin(std::clamp(axis.y(), -1.0, 1.0));
}

/// The LED a glint's ray points at after reflection off the headset eye's cornea at `pose`.
std::pair<int, double> nearest_led(const CorneaModel& model, const Ray& ray_in_hmd,
                                   const std::vector<Vec3>& leds, const EyePose& pose) {
  return detail::nearest_led(model, ray_in_hmd, leds, pose.center, pose.angles, model.nominal);
}

}  // namespace

std::string ModelGazeOptions::validate() const {
  if (pupil_points < 5) return "pupil_points must be at least 5";
  if (min_glints < 2) return "min_glints must be at least 2 (two glints fix the cornea's centre)";
  if (!(match_deg > 0.0 && match_deg < 90.0)) return "match_deg must be in (0, 90)";
  if (!(glint_sigma_deg > 0.0) || !std::isfinite(glint_sigma_deg)) return "glint_sigma_deg must be > 0";
  if (!(pupil_sigma_mm > 0.0) || !std::isfinite(pupil_sigma_mm)) return "pupil_sigma_mm must be > 0";
  if (!(max_center_shift_mm > 0.0) || !std::isfinite(max_center_shift_mm))
    return "max_center_shift_mm must be > 0";
  if (!(display_wavelength_nm > 0.0) || !std::isfinite(display_wavelength_nm))
    return "display_wavelength_nm must be > 0";
  return {};
}

ModelGazeSolver::ModelGazeSolver(const sim::Scene& headset, ModelGazeOptions options)
    : headset_(without_eyelids(headset)), options_(options) {
  if (const std::string why = options_.validate(); !why.empty()) throw InputError("model gaze: " + why);
  // camera_to_eye_chain ends with the cornea (one surface for glints, two for the pupil); what
  // comes before it does not move with the eye.
  const optics::Chain pupil_chain = sim::camera_to_eye_chain(headset_, false);
  const optics::Chain glint_chain = sim::camera_to_eye_chain(headset_, true);
  for (auto c = pupil_chain.begin(); c != pupil_chain.end() - 2; ++c)
    if (options_.through_lens || c->name.rfind("lens_", 0) != 0) camera_side_.push_back(*c);
  const Pose system_from_hmd = (headset_.eye.hmd_from_eye() * headset_.eye.eye_from_system()).inverse();
  // The cornea without its rim: a glint or pupil ray near the limbus stays defined while the pose
  // moves (the solver's difference steps would otherwise fall off the edge).
  const auto to_system = [&](optics::ChainSurface c) {
    c.frame_from_surface = system_from_hmd * c.frame_from_surface;
    c.surface.aperture = optics::Unbounded{};
    return c;
  };
  if (options_.corneal_refraction)
    cornea_refract_ = {to_system(pupil_chain[pupil_chain.size() - 2]), to_system(pupil_chain.back())};
  // With spectacles the glint chain goes on out through their lens: the reflection is 2 from its end.
  cornea_reflect_ = {to_system(glint_chain[glint_chain.size() - (headset_.eye.spectacles ? 3 : 1)])};
  for (int i = 0; i < headset_.leds.count; ++i) leds_in_hmd_.push_back(headset_.leds.led_position_in_hmd(i));
}

std::optional<Ray> ModelGazeSolver::eye_side_ray(const Vec2& px) const {
  const std::optional<Ray> in_camera = headset_.camera.intrinsics.pixel_ray(px);
  if (!in_camera) return std::nullopt;
  const optics::ChainTrace t =
      optics::trace_chain(camera_side_, optics::transform(headset_.camera.hmd_from_camera, *in_camera));
  if (t.status != optics::TraceStatus::kOk) return std::nullopt;
  return t.ray;
}

std::vector<Ray> ModelGazeSolver::pupil_rays(const optics::Ellipse& pupil) const {
  std::vector<Ray> rays;
  for (int k = 0; k < options_.pupil_points; ++k)
    if (const auto ray = eye_side_ray(pupil.point_at(2.0 * std::numbers::pi * k / options_.pupil_points)))
      rays.push_back(*ray);
  return rays;
}

ModelGaze ModelGazeSolver::solve(const GazeObservation& observation, const std::optional<Vec3>& prior_center_in_hmd,
                                 bool hold_center, ModelGaze* held_at_prior) const {
  ModelGaze out;  // until solved: why not
  const sim::Eye& eye = headset_.eye;
  const CorneaModel model{&cornea_refract_, &cornea_reflect_, detail::shape_of(eye), eye.pupil_plane_z(), eye.torsion};
  const auto back_trace = [&](const Vec2& px) { return eye_side_ray(px); };
  const std::vector<Ray> pupil_rays = this->pupil_rays(observation.pupil);
  if (pupil_rays.size() < 5) {
    out.why = "fewer than 5 points of the pupil ellipse trace back through the hot mirror and the lens";
    return out;
  }
  std::vector<std::optional<Ray>> glint_rays;
  for (const Vec2& g : observation.glints_px) glint_rays.push_back(back_trace(g));

  // The start: the centre at the prior, the axis towards the pupil centre's ray where it passes
  // the pupil's distance from the centre (refraction left out), the headset eye's pupil radius.
  EyePose pose{};
  const Vec3 prior = prior_center_in_hmd.value_or(eye.center_in_hmd);
  for (int k = 0; k < 3; ++k) pose.center[k] = prior[k];
  double radius = eye.pupil_radius;
  {
    const double depth = eye.apex_distance - model.pupil_plane_z;
    const std::optional<Ray> c = back_trace(observation.pupil.center);
    Vec3 axis = (c ? c->origin : pupil_rays.front().origin) - prior;
    if (c) {
      // |o + t d − prior| = depth, the root nearer the camera.
      const Vec3 m = c->origin - prior;
      const double b = m.dot(c->direction), disc = b * b - (m.squaredNorm() - depth * depth);
      axis = m + (disc >= 0.0 ? -b - std::sqrt(disc) : -b) * c->direction;
    }
    angles_of_axis(axis.normalized(), pose.angles);
  }

  // The glint ring's centre, which reflects towards the LED ring's centre (exactly for a sphere
  // centred on the ring's axis; close otherwise): with a weak pull to the prior, it places the
  // cornea well enough for the glints to be matched to their LEDs.
  std::optional<Ray> ring_center_ray;
  Vec3 ring_center_in_hmd = Vec3::Zero();
  for (const Vec3& l : leds_in_hmd_) ring_center_in_hmd += l / static_cast<double>(leds_in_hmd_.size());
  {
    std::vector<tracking::Glint> glints;
    for (const Vec2& g : observation.glints_px) glints.push_back(tracking::Glint{g, 1.0, 1.0});
    if (const std::optional<optics::Ellipse> ring = tracking::glint_ring_ellipse(glints))
      ring_center_ray = back_trace(ring->center);
  }

  const auto run = [&](const std::vector<std::pair<std::size_t, int>>& matched, bool free_center,
                       bool ring_start) {
    ceres::Problem problem;
    const double sigma_rad = options_.glint_sigma_deg * kDeg;
    // A block goes in only when its ray meets the cornea at the start.
    const auto add = [&](ceres::CostFunction* cost, ceres::LossFunction* loss, bool meets,
                         std::vector<double*> blocks) {
      if (!meets) {
        delete cost;
        delete loss;
        return false;
      }
      problem.AddResidualBlock(cost, loss, blocks);
      return true;
    };
    int added = 0;
    double probe[3];
    for (const Ray& ray : pupil_rays) {
      const PupilResidual r{&model, ray, options_.pupil_sigma_mm};
      if (add(new ceres::NumericDiffCostFunction<PupilResidual, ceres::FORWARD, 1, 3, 2, 1>(new PupilResidual(r)),
              nullptr, r.evaluate(pose.center, pose.angles, &radius, probe), {pose.center, pose.angles, &radius}))
        ++added;
    }
    if (added < 5) return false;
    const auto add_glint = [&](const Ray& ray, const Vec3& led, ceres::LossFunction* loss) {
      const GlintResidual r{&model, ray, led, sigma_rad};
      add(new ceres::NumericDiffCostFunction<GlintResidual, ceres::FORWARD, 3, 3, 2>(new GlintResidual(r)), loss,
          r.evaluate(pose.center, pose.angles, probe), {pose.center, pose.angles});
    };
    for (const auto& [g, led] : matched)
      add_glint(*glint_rays[g], leds_in_hmd_[static_cast<std::size_t>(led)], new ceres::HuberLoss(3.0));
    if (ring_start && ring_center_ray) {
      add_glint(*ring_center_ray, ring_center_in_hmd, nullptr);
      add(new ceres::AutoDiffCostFunction<CenterPrior, 3, 3>(new CenterPrior{prior, kPriorMm}), nullptr, true,
          {pose.center});
    }
    if (!free_center) problem.SetParameterBlockConstant(pose.center);
    ceres::Solver::Summary summary;
    ceres::Solve(detail::quiet_solver(ceres::DENSE_QR, 50, 1e-10), &problem, &summary);
    return summary.IsSolutionUsable();
  };

  // The pupil alone with the centre held at the prior: the answer without glints, and one start.
  const EyePose start = pose;
  const double start_radius = radius;
  if (!run({}, false, false)) {
    out.why = "the pupil ellipse does not fit an eye at the prior centre (its rays miss the cornea)";
    return out;
  }
  const EyePose held = pose;
  const double held_radius = radius;

  // Glints to LEDs by the nearest reflected direction, then the whole pose; again with the
  // matching that pose gives, until the matching holds. From two starts (the held pose, and the
  // glint ring's centre pulled to the LED ring's): the one that matches more glints wins.
  struct Fit {
    EyePose pose;
    double radius;
    std::vector<std::pair<std::size_t, int>> matched;
    double cost;
  };
  const auto match_and_fit = [&]() -> std::optional<Fit> {
    std::vector<std::pair<std::size_t, int>> matched;
    for (int round = 0; round < 4; ++round) {
      const std::vector<std::pair<std::size_t, int>> next = detail::match_glints(
          model, glint_rays, leds_in_hmd_, pose.center, pose.angles, model.nominal, options_.match_deg * kDeg);
      if (round > 0 && next == matched) break;
      matched = next;
      if (static_cast<int>(matched.size()) < options_.min_glints || !run(matched, true, false)) return std::nullopt;
    }
    double cost = 0.0;
    for (const auto& [g, led] : matched) {
      const auto [nearest, angle] = nearest_led(model, *glint_rays[g], leds_in_hmd_, pose);
      cost += angle * angle;
    }
    return Fit{pose, radius, matched, cost};
  };
  // The fit that matches the most glints wins, then the one with the smaller misfit; a centre
  // further from the prior than a headset can slip is a wrong matching and does not count.
  std::optional<Fit> best;
  const auto consider = [&] {
    std::optional<Fit> f = match_and_fit();
    if (!f || (Vec3(f->pose.center[0], f->pose.center[1], f->pose.center[2]) - prior).norm() >
                  options_.max_center_shift_mm)
      return;
    if (!best || f->matched.size() > best->matched.size() ||
        (f->matched.size() == best->matched.size() && f->cost < best->cost))
      best = f;
  };
  // Fewer glints matched than 4 in 5 LEDs: the start may have been too far off for the matching
  // (a slip at a wide gaze), or the lids hide glints; more starts are tried.
  const std::size_t enough =
      std::max<std::size_t>(static_cast<std::size_t>(options_.min_glints), leds_in_hmd_.size() * 4 / 5);
  if (!hold_center) {
    consider();
    if (ring_center_ray && (!best || best->matched.size() < enough)) {
      pose = start;
      radius = start_radius;
      if (run({}, true, true)) consider();
    }
    // Up to twelve more, the centre moved 1.5 and then 3 mm along each HMD axis, each with the
    // pupil alone first.
    for (int k = 0; k < 12 && (!best || best->matched.size() < enough); ++k) {
      pose = start;
      radius = start_radius;
      pose.center[(k / 2) % 3] += (k % 2 == 0 ? 1.0 : -1.0) * (k < 6 ? 1.5 : 3.0);
      if (run({}, false, false)) consider();
    }
  }
  // The answer at a pose: the eye's frames, the visual axis to the display, the residuals.
  const auto describe = [&](EyePose at, double r, const std::vector<std::pair<std::size_t, int>>& matched,
                            bool from_glints) {
    ModelGaze g;
    g.glint_led.assign(observation.glints_px.size(), -1);
    sim::Eye solved = eye;
    solved.center_in_hmd = Vec3(at.center[0], at.center[1], at.center[2]);
    solved.yaw = at.angles[0];
    solved.pitch = at.angles[1];
    solved.pupil_radius = r;
    const Pose hmd_from_sys = solved.hmd_from_eye() * solved.eye_from_system();
    g.solved = true;
    g.center_from_glints = from_glints;
    g.eye_center_in_hmd = solved.center_in_hmd;
    g.optical_axis = solved.optical_axis_in_hmd();
    g.visual_axis = solved.visual_axis_in_hmd();
    g.cornea_center_in_hmd =
        hmd_from_sys * Vec3(0.0, 0.0, 1.0 / optics::vertex_curvature(eye.optics.surfaces[0].surface.shape));
    g.pupil_center_in_hmd = hmd_from_sys * Vec3(0.0, 0.0, model.pupil_plane_z);
    g.yaw_deg = solved.yaw / kDeg;
    g.pitch_deg = solved.pitch / kDeg;
    g.pupil_diameter_mm = 2.0 * r;
    if (from_glints) {
      g.glints_used = static_cast<int>(matched.size());
      double sum = 0.0;
      for (const auto& [k, led] : matched) {
        g.glint_led[k] = led;
        sum += std::pow(nearest_led(model, *glint_rays[k], leds_in_hmd_, at).second, 2);
      }
      g.glint_rms_deg = std::sqrt(sum / static_cast<double>(matched.size())) / kDeg;
    }
    g.pupil_rms_mm = detail::pupil_rms_mm(model, pupil_rays, at.center, at.angles, r, model.nominal).value_or(0.0);
    std::string why;
    g.display_px =
        display_point(headset_, g.cornea_center_in_hmd, g.visual_axis, options_.display_wavelength_nm, why);
    return g;
  };
  if (held_at_prior) *held_at_prior = describe(held, held_radius, {}, false);
  return best ? describe(best->pose, best->radius, best->matched, true) : describe(held, held_radius, {}, false);
}

ModelGazeSequence::ModelGazeSequence(const ModelGazeSolver& solver, int window) : solver_(solver), window_(window) {
  if (window < 1) throw InputError("model gaze: the window must hold at least 1 frame");
}

ModelGaze ModelGazeSequence::track(const GazeObservation& observation) {
  const auto median = [&] {
    Vec3 m;
    for (int k = 0; k < 3; ++k) {
      std::vector<double> v;
      for (const Vec3& c : centers_) v.push_back(c[k]);
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      m[k] = v[v.size() / 2];
    }
    return m;
  };
  // The held answer is the pupil fitted with the centre at the last frames' median, which the
  // frame's own solve computes first (its start).
  const bool held = centers_.size() >= 3;
  const std::optional<Vec3> prior = centers_.empty() ? std::nullopt : std::optional<Vec3>(median());
  const std::size_t in_window = centers_.size();
  ModelGaze at_median;
  const ModelGaze own = solver_.solve(observation, prior, false, held ? &at_median : nullptr);
  if (own.solved && own.center_from_glints) {
    centers_.push_back(own.eye_center_in_hmd);
    if (static_cast<int>(centers_.size()) > window_) centers_.pop_front();
  }
  if (!held || !at_median.solved) return own;
  if (own.solved && own.center_from_glints) {
    at_median.frame_center_in_hmd = own.eye_center_in_hmd;
    at_median.glint_led = own.glint_led;
    at_median.glints_used = own.glints_used;
    at_median.glint_rms_deg = own.glint_rms_deg;
  }
  at_median.window_frames = static_cast<int>(in_window);
  return at_median;
}

}  // namespace hmd::calib
