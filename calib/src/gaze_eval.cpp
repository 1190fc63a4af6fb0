#include "hmd/calib/gaze_eval.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "hmd/calib/pupil_eye_model.hpp"
#include "hmd/core/error.hpp"
#include "hmd/sim/lens_mask.hpp"
#include "hmd/sim/renderer.hpp"
#include "hmd/tracking/eye_image.hpp"
#include "hmd/tracking/pupil.hpp"
#include "newton2d.hpp"
#include "statistics.hpp"

namespace hmd::calib {

tracking::TrackerOptions gaze_chain_tracker() {
  tracking::TrackerOptions o;
  o.method = tracking::TrackMethod::kStengel;
  return o;
}
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

/// Display targets: the smallest k × k grid over the bounding box of the table's screen points
/// (clipped to the panel, 5 % in from each side) with at least `count` points inside the hull of
/// those screen points; all of its points inside the hull.
std::vector<Eigen::Vector2d> target_grid(const gaze_lut::GazeLut& lut, int count) {
  std::vector<cv::Point2f> screen;
  for (const gaze_lut::GazeLutSample& s : lut.samples)
    screen.emplace_back(static_cast<float>(s.screen_px.x()), static_cast<float>(s.screen_px.y()));
  std::vector<cv::Point2f> hull;
  cv::convexHull(screen, hull);
  const cv::Rect2f box = cv::boundingRect(hull);
  const double x0 = std::max(0.0, static_cast<double>(box.x)), y0 = std::max(0.0, static_cast<double>(box.y));
  const double x1 = std::min(lut.screen_px[0] - 1.0, static_cast<double>(box.x + box.width));
  const double y1 = std::min(lut.screen_px[1] - 1.0, static_cast<double>(box.y + box.height));
  const double mx = 0.05 * (x1 - x0), my = 0.05 * (y1 - y0);
  for (int k = std::max(2, static_cast<int>(std::sqrt(count))); k < 200; ++k) {
    std::vector<Eigen::Vector2d> inside;
    for (int j = 0; j < k; ++j)
      for (int i = 0; i < k; ++i) {
        const Eigen::Vector2d p(x0 + mx + (x1 - x0 - 2 * mx) * i / (k - 1),
                                y0 + my + (y1 - y0 - 2 * my) * j / (k - 1));
        if (cv::pointPolygonTest(hull, cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y())),
                                 false) > 0)
          inside.push_back(p);
      }
    if (static_cast<int>(inside.size()) >= count) return inside;
  }
  return {};
}

}  // namespace

cv::Mat frame_from_sensor(const sim::SensorImage& image) {
  cv::Mat f(image.height, image.width, CV_32FC1);
  const double full = (1 << image.bits) - 1;
  for (int i = 0; i < image.width * image.height; ++i)
    f.ptr<float>()[i] = static_cast<float>(image.dn[static_cast<std::size_t>(i)] / full);
  return f;
}

std::optional<Rotation> rotation_for_target(const sim::Scene& scene, const Eigen::Vector2d& target_px,
                                            const LutBuildOptions& options) {
  const sim::Scene optics = without_eyelids(scene);
  const auto screen = [&](const Eigen::Vector2d& q) -> std::optional<Eigen::Vector2d> {
    std::string why;
    const auto s = trace_gaze_sample(posed(optics, {q.x(), q.y()}), options, why);
    return s ? std::optional<Eigen::Vector2d>(s->screen_px) : std::nullopt;
  };
  // Yaw and pitch in degrees, from straight ahead; steps of at most 5°.
  const std::optional<Eigen::Vector2d> q = newton_2d(
      [&](const Eigen::Vector2d& at) -> std::optional<Eigen::Vector2d> {
        const std::optional<Eigen::Vector2d> s = screen(at);
        return s ? std::optional<Eigen::Vector2d>(*s - target_px) : std::nullopt;
      },
      Eigen::Vector2d::Zero(), 1e-3, 1e-3, 5.0);
  if (!q) return std::nullopt;
  return Rotation{q->x(), q->y()};
}

std::optional<LookingAt> render_looking_at(const sim::Scene& scene, const Eigen::Vector2d& target_px,
                                           const LutBuildOptions& options, int spp, std::uint64_t seed,
                                           int threads) {
  const std::optional<Rotation> r = rotation_for_target(scene, target_px, options);
  if (!r) return std::nullopt;
  const sim::Scene s = posed(scene, *r);
  sim::RenderOptions ro;
  ro.spp = spp;
  ro.seed = seed;
  ro.threads = threads;
  const sim::RenderResult rendered = sim::render(s, ro);
  return LookingAt{*r, sim::expose(s, rendered.radiance, seed)};
}

sim::Scene slipped(const sim::Scene& scene, const HeadsetSlip& slip) {
  sim::Scene s = scene;
  const double k = std::numbers::pi / 180.0;
  const Eigen::Matrix3d hmd_turn = (Eigen::AngleAxisd(slip.yaw_deg * k, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(slip.pitch_deg * k, Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix();
  // The eye in the moved headset's frame: p_new = R⁻¹ (p_old − t).
  s.eye.center_in_hmd = hmd_turn.transpose() * (scene.eye.center_in_hmd - slip.translation_mm);
  return s;
}

std::string GazeEvalOptions::validate() const {
  if (targets < 1) return "targets must be at least 1";
  if (!slip.translation_mm.allFinite() || !std::isfinite(slip.yaw_deg) || !std::isfinite(slip.pitch_deg))
    return "slip must be finite numbers";
  if (slip.translation_mm.norm() > 10.0 || std::abs(slip.yaw_deg) > 10.0 || std::abs(slip.pitch_deg) > 10.0)
    return "slip must be within 10 mm and 10 deg (a headset that has moved further is off the head)";
  if (spp < 1) return "spp must be at least 1";
  if (threads < 0) return "threads must be 0 (every core) or more";
  if (tracker != tracking::TrackMethod::kStengel && tracker != tracking::TrackMethod::kHybrid)
    return "tracker must be stengel or hybrid";
  return lut.validate();
}

Eigen::Matrix4d camera_from_hmd_through_mirror(const sim::Scene& scene) {
  const optics::Pose& mirror = scene.mirror.hmd_from_mirror;
  const Eigen::Vector3d n = mirror.linear().col(2), o = mirror.translation();
  Eigen::Matrix4d reflect = Eigen::Matrix4d::Identity();
  reflect.topLeftCorner<3, 3>() -= 2.0 * n * n.transpose();
  reflect.topRightCorner<3, 1>() = 2.0 * n.dot(o) * n;
  return scene.camera.hmd_from_camera.inverse().matrix() * reflect;
}

std::vector<GazeEvaluation> evaluate_gaze(const sim::Scene& scene,
                                          const std::vector<const gaze_lut::GazeLutIndex*>& luts,
                                          const GazeEvalOptions& options,
                                          const std::function<void(int, int)>& progress,
                                          const ModelGazeSolver* model) {
  if (const std::string why = options.validate(); !why.empty()) throw InputError("eval gaze: " + why);
  if (luts.empty()) throw InputError("eval gaze: no table to evaluate");
  const sim::Scene truth_scene = slipped(scene, options.slip);
  const std::vector<Eigen::Vector2d> grid = target_grid(luts[0]->lut(), options.targets);
  if (grid.empty()) throw InputError("eval gaze: the table's screen points span no area to put targets in");
  std::vector<std::uint8_t> mask_bytes = sim::compute_lens_mask(truth_scene);
  const cv::Mat mask = cv::Mat(truth_scene.camera.intrinsics.height, truth_scene.camera.intrinsics.width,
                               CV_8UC1, mask_bytes.data()) != 0;
  tracking::TrackerOptions tracker = gaze_chain_tracker();
  tracker.method = options.tracker;
  tracker.eye_center_px = tracking::lens_mask_centroid(mask);
  const std::size_t n = luts.size() + (model ? 3 : 0);
  std::optional<ModelGazeSequence> sequence;
  std::optional<PupilEyeModel> pupils;
  if (model) {
    sequence.emplace(*model);
    pupils.emplace(*model);
  }
  std::vector<GazeEvaluation> out(n);
  std::vector<std::vector<double>> deg(n), px(n);
  const sim::Scene truth_optics = without_eyelids(truth_scene);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    const std::optional<LookingAt> looking =
        render_looking_at(truth_scene, grid[i], options.lut, options.spp, options.seed + i, options.threads);
    if (!looking) {
      for (GazeEvaluation& e : out) ++e.unreachable;
      if (progress) progress(static_cast<int>(i) + 1, static_cast<int>(grid.size()));
      continue;
    }
    const cv::Mat frame = frame_from_sensor(looking->image);
    const tracking::PupilResult tracked = tracking::track_pupil(frame, mask, tracker);
    const sim::Eye truth_eye = posed(truth_optics, looking->rotation).eye;
    const Eigen::Vector3d truth = truth_eye.visual_axis_in_hmd();
    for (std::size_t l = 0; l < luts.size(); ++l) {
      GazeTarget t;
      t.target_px = grid[i];
      t.rotation = looking->rotation;
      t.state = to_string(tracked.state);
      t.true_eye_center_in_hmd = truth_eye.center_in_hmd;
      t.true_optical_axis_in_hmd = truth_eye.optical_axis_in_hmd();
      t.true_pupil_diameter_mm = 2.0 * truth_eye.pupil_radius;
      if (tracked.ellipse) {
        t.pupil_ellipse = tracked.ellipse;
        t.pupil_px = tracked.ellipse->center;
        const gaze_lut::GazeLutIndex::Result q = luts[l]->query(*t.pupil_px);
        t.screen_px = q.screen_px;
        t.inside = q.inside;
        t.screen_error_px = (q.screen_px - grid[i]).norm();
        t.angle_error_deg = std::atan2(q.view.cross(truth).norm(), q.view.dot(truth)) * kDeg;
        deg[l].push_back(t.angle_error_deg);
        px[l].push_back(t.screen_error_px);
      } else {
        ++out[l].lost;
      }
      out[l].targets.push_back(t);
    }
    if (model) {
      // The model-based gaze of this frame alone, in the sequence of the frames so far, and from
      // their pupils alone (the centre refitted over the window, no glints).
      std::optional<GazeObservation> o;
      if (tracked.ellipse) {
        o = GazeObservation{*tracked.ellipse, {}};
        for (const tracking::Glint& glint : tracked.glints) o->glints_px.push_back(glint.center_px);
      }
      for (int variant = 0; variant < 3; ++variant) {
        const std::optional<ModelGaze> g =
            !o             ? std::nullopt
            : variant == 0 ? std::optional<ModelGaze>(model->solve(*o))
            : variant == 1 ? std::optional<ModelGaze>(sequence->track(*o))
                           : std::optional<ModelGaze>(pupils->track(*o));
        GazeEvaluation& e = out[luts.size() + static_cast<std::size_t>(variant)];
        GazeTarget t = out[0].targets.back();  // the frame's target, truth and tracked pupil
        t.pupil_px.reset();
        t.screen_px.reset();
        t.inside = false;
        t.screen_error_px = t.angle_error_deg = 0.0;
        t.why = !g ? "no pupil" : !g->solved ? g->why : !g->display_px ? "the visual axis misses the display" : "";
        if (g) {
          t.glints_seen = static_cast<int>(o->glints_px.size());
          t.glints_used = g->glints_used;
        }
        if (g && g->solved && g->display_px) {
          t.pupil_px = tracked.ellipse->center;
          t.screen_px = *g->display_px;
          t.inside = true;
          t.screen_error_px = (*g->display_px - grid[i]).norm();
          t.angle_error_deg = std::atan2(g->visual_axis.cross(truth).norm(), g->visual_axis.dot(truth)) * kDeg;
          const Eigen::Vector3d optical = truth_eye.optical_axis_in_hmd();
          t.optical_axis_error_deg = std::atan2(g->optical_axis.cross(optical).norm(), g->optical_axis.dot(optical)) * kDeg;
          t.eye_center_error_mm = (g->eye_center_in_hmd - truth_eye.center_in_hmd).norm();
          t.pupil_diameter_error_mm = g->pupil_diameter_mm - 2.0 * truth_eye.pupil_radius;
          t.window_frames = g->window_frames;
          t.center_from_glints = variant < 2 && (g->center_from_glints || g->window_frames > 0);
          deg[luts.size() + static_cast<std::size_t>(variant)].push_back(t.angle_error_deg);
          px[luts.size() + static_cast<std::size_t>(variant)].push_back(t.screen_error_px);
        } else {
          ++e.lost;
        }
        e.targets.push_back(t);
      }
    }
    if (progress) progress(static_cast<int>(i) + 1, static_cast<int>(grid.size()));
  }
  for (std::size_t l = 0; l < n; ++l) {
    std::sort(deg[l].begin(), deg[l].end());
    std::sort(px[l].begin(), px[l].end());
    out[l].median_deg = detail::rank_quantile(deg[l], 0.5);
    out[l].p95_deg = detail::rank_quantile(deg[l], 0.95);
    out[l].max_deg = detail::rank_quantile(deg[l], 1.0);
    out[l].median_px = detail::rank_quantile(px[l], 0.5);
    out[l].max_px = detail::rank_quantile(px[l], 1.0);
  }
  for (std::size_t v = luts.size(); v < n; ++v) {
    GazeEvaluation& m = out[v];
    std::vector<double> center, pupil;
    for (const GazeTarget& t : m.targets)
      if (t.eye_center_error_mm) {
        center.push_back(*t.eye_center_error_mm);
        pupil.push_back(std::abs(*t.pupil_diameter_error_mm));
        m.center_from_glints += t.center_from_glints ? 1 : 0;
      }
    std::sort(center.begin(), center.end());
    std::sort(pupil.begin(), pupil.end());
    m.center_median_mm = detail::rank_quantile(center, 0.5);
    m.center_p95_mm = detail::rank_quantile(center, 0.95);
    m.pupil_median_mm = detail::rank_quantile(pupil, 0.5);
    m.pupil_p95_mm = detail::rank_quantile(pupil, 0.95);
  }
  return out;
}

GazeEvaluation evaluate_gaze(const sim::Scene& scene, const gaze_lut::GazeLutIndex& lut,
                             const GazeEvalOptions& options, const std::function<void(int, int)>& progress) {
  return evaluate_gaze(scene, std::vector<const gaze_lut::GazeLutIndex*>{&lut}, options, progress).front();
}

cv::Mat draw_gaze_errors(const GazeEvaluation& e, int width_px, int height_px) {
  cv::Mat rgb(height_px, width_px, CV_8UC3, cv::Scalar(20, 20, 20));
  std::vector<const GazeTarget*> tracked;
  for (const GazeTarget& t : e.targets)
    if (t.screen_px) tracked.push_back(&t);
  const auto colour = [](double deg) {
    const double f = std::min(deg / 1.0, 1.0);
    return cv::Vec3b(static_cast<std::uint8_t>(255 * f), static_cast<std::uint8_t>(255 * (1 - f)), 0);
  };
  if (!tracked.empty()) {
    // Nearest-target colouring within the targets' grid spacing of some target.
    double spacing = std::numeric_limits<double>::infinity();
    for (const GazeTarget* a : tracked)
      for (const GazeTarget* b : tracked)
        if (a != b) spacing = std::min(spacing, (a->target_px - b->target_px).norm());
    if (!std::isfinite(spacing)) spacing = 0.1 * std::min(width_px, height_px);
    for (int y = 0; y < height_px; ++y)
      for (int x = 0; x < width_px; ++x) {
        const Eigen::Vector2d p(x, y);
        const GazeTarget* best = nullptr;
        double d = std::numeric_limits<double>::infinity();
        for (const GazeTarget* t : tracked)
          if (const double dt = (t->target_px - p).norm(); dt < d) {
            d = dt;
            best = t;
          }
        if (d <= spacing) rgb.at<cv::Vec3b>(y, x) = colour(best->angle_error_deg);
      }
  }
  for (const GazeTarget& t : e.targets) {
    const cv::Point c(static_cast<int>(std::lround(t.target_px.x())),
                      static_cast<int>(std::lround(t.target_px.y())));
    if (!t.screen_px) {
      cv::circle(rgb, c, 6, cv::Scalar(40, 80, 255), -1, cv::LINE_AA);
      continue;
    }
    cv::drawMarker(rgb, c, cv::Scalar(255, 255, 255), cv::MARKER_CROSS, 9, 1, cv::LINE_AA);
    const cv::Point m(static_cast<int>(std::lround(t.screen_px->x())),
                      static_cast<int>(std::lround(t.screen_px->y())));
    cv::line(rgb, c, m, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  return rgb;
}

}  // namespace hmd::calib
