#include "hmd/calib/glint_features.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/renderer.hpp"
#include "hmd/tracking/ellipse_fit.hpp"
#include "hmd/tracking/glints.hpp"
#include "newton2d.hpp"

namespace hmd::calib {

std::optional<GlintFeatures> label_glint_features(const sim::Scene& scene) {
  const sim::Labels labels = sim::compute_labels(scene);
  if (!labels.pupil_ellipse) return std::nullopt;
  std::vector<Vec2> glints;
  for (const sim::GlintLabel& g : labels.glints)
    if (g.position_px && !g.occluded) glints.push_back(*g.position_px);
  if (glints.size() < 5) return std::nullopt;
  const tracking::EllipseFit ring = tracking::fit_ellipse_direct(glints);
  if (!ring.ellipse) return std::nullopt;
  return GlintFeatures{ring.ellipse->center, ring.ellipse->semi_major + ring.ellipse->semi_minor,
                       labels.pupil_ellipse->center, static_cast<int>(glints.size())};
}

namespace {

/// A glint's centre for step 6: the centroid of the excess over the brightest pixel of the border of
/// a 7 × 7 window round it, twice. A fixed window and a level at the border's top make the estimate
/// vary smoothly as the spot moves over the pixel grid (the tracker's component box changes size in
/// steps), and keep the iris and pupil round the glint out of it.
Vec2 refined_glint_center(const cv::Mat& frame, Vec2 c) {
  for (int pass = 0; pass < 2; ++pass) {
    const int cx = static_cast<int>(std::lround(c.x())), cy = static_cast<int>(std::lround(c.y()));
    if (cx < 3 || cy < 3 || cx + 3 >= frame.cols || cy + 3 >= frame.rows) return c;
    float level = 0.0f;
    for (int d = -3; d <= 3; ++d)
      level = std::max({level, frame.at<float>(cy - 3, cx + d), frame.at<float>(cy + 3, cx + d),
                        frame.at<float>(cy + d, cx - 3), frame.at<float>(cy + d, cx + 3)});
    Vec2 sum = Vec2::Zero();
    double weight = 0.0;
    for (int y = cy - 2; y <= cy + 2; ++y)
      for (int x = cx - 2; x <= cx + 2; ++x) {
        const double w = std::max(0.0f, frame.at<float>(y, x) - level);
        sum += w * Vec2(x, y);
        weight += w;
      }
    if (!(weight > 0.0)) return c;
    c = sum / weight;
  }
  return c;
}

}  // namespace

std::optional<GlintFeatures> frame_glint_features(const cv::Mat& frame, const Ellipse& pupil) {
  CV_Assert(frame.type() == CV_32FC1);
  // The LED ring's glints lie round the pupil; specks on the skin and lashes farther out would
  // outnumber them in a RANSAC over the whole lens region.
  const double reach = std::max(2.5 * pupil.semi_major, 60.0);
  cv::Mat near = cv::Mat::zeros(frame.size(), CV_8UC1);
  cv::circle(near,
             cv::Point(static_cast<int>(std::lround(pupil.center.x())),
                       static_cast<int>(std::lround(pupil.center.y()))),
             static_cast<int>(std::lround(reach)), 255, cv::FILLED);
  std::vector<tracking::Glint> glints = tracking::detect_glints(frame, near);
  for (tracking::Glint& g : glints) g.center_px = refined_glint_center(frame, g.center_px);
  const std::optional<Ellipse> ring = tracking::glint_ring_ellipse(glints);
  if (!ring) return std::nullopt;
  GlintFeatures f{ring->center, ring->semi_major + ring->semi_minor, pupil.center,
                  static_cast<int>(glints.size())};
  double sum = 0.0;
  for (const tracking::Glint& g : glints)
    if (const double d = tracking::ellipse_distance(*ring, g.center_px); d <= 1.5) {
      sum += d * d;
      ++f.ring_glints;
    }
  f.ring_rms_px = std::sqrt(sum / f.ring_glints);
  return f;
}

std::optional<GlintFeatures> rendered_glint_features(const sim::Scene& scene, int spp) {
  const sim::Labels labels = sim::compute_labels(scene);
  if (!labels.pupil_ellipse) return std::nullopt;
  // The window: the visible glints' box grown by 12 px, within the image.
  const optics::Camera& cam = scene.camera.intrinsics;
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const sim::GlintLabel& g : labels.glints)
    if (g.position_px && !g.occluded) {
      x0 = std::min(x0, g.position_px->x());
      y0 = std::min(y0, g.position_px->y());
      x1 = std::max(x1, g.position_px->x());
      y1 = std::max(y1, g.position_px->y());
    }
  if (x1 < x0) return std::nullopt;
  const cv::Rect window =
      cv::Rect(cv::Point(static_cast<int>(std::floor(x0)) - 12, static_cast<int>(std::floor(y0)) - 12),
               cv::Point(static_cast<int>(std::ceil(x1)) + 13, static_cast<int>(std::ceil(y1)) + 13)) &
      cv::Rect(0, 0, cam.width, cam.height);
  sim::Scene quiet = scene;  // the mean signal: a table is not a noisy capture
  quiet.camera.sensor.shot_noise = false;
  quiet.camera.sensor.read_noise_e = 0.0;
  sim::RenderOptions ro;
  ro.spp = spp;
  ro.window = {window.x, window.y, window.width, window.height};
  ro.mask_outside_window = false;  // only the window's radiance is read
  const sim::RenderResult r = sim::render(quiet, ro);
  return frame_glint_features(frame_from_sensor(sim::expose(quiet, r.radiance, 1)), *labels.pupil_ellipse);
}

std::optional<CharacteristicGaze> characteristic_gaze(const sim::Scene& scene) {
  const sim::Scene optics = without_eyelids(scene);
  const auto features = [&](const Eigen::Vector2d& q) {
    return label_glint_features(posed(optics, {q.x(), q.y()}));
  };
  const std::optional<Eigen::Vector2d> q = newton_2d(
      [&](const Eigen::Vector2d& at) -> std::optional<Eigen::Vector2d> {
        const std::optional<GlintFeatures> f = features(at);
        return f ? std::optional<Eigen::Vector2d>(f->glint_center_px - f->pupil_center_px) : std::nullopt;
      },
      Eigen::Vector2d::Zero(), 1e-3, 0.01, 5.0);
  if (!q) return std::nullopt;
  const std::optional<GlintFeatures> f = features(*q);
  if (!f) return std::nullopt;
  return CharacteristicGaze{{q->x(), q->y()}, *f};
}


}  // namespace hmd::calib
