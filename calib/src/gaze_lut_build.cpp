#include "hmd/calib/gaze_lut_build.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <tbb/parallel_for.h>
#include <opencv2/imgproc.hpp>

#include "hmd/core/error.hpp"
#include "hmd/optics/chain.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/spectacles.hpp"
#include "statistics.hpp"

namespace hmd::calib {

std::string LutBuildOptions::validate() const {
  if (samples < 3 || samples > 100000) return "samples must lie within 3 … 100000";
  if (!(max_eccentricity_deg > 0.0 && max_eccentricity_deg < 90.0))
    return "max_eccentricity_deg must lie in (0, 90)";
  if (!(display_wavelength_nm > 0.0)) return "display_wavelength_nm must be positive";
  if (pupil_points < 5) return "pupil_points must be at least 5";
  return {};
}

sim::Scene posed(const sim::Scene& scene, const Rotation& r) {
  sim::Scene s = scene;
  sim::set_gaze(s, r.yaw_deg * std::numbers::pi / 180.0, r.pitch_deg * std::numbers::pi / 180.0);
  return s;
}

sim::Scene without_eyelids(const sim::Scene& scene) {
  sim::Scene s = scene;
  s.eye.eyelids.clear();
  s.eye.eyelids_file.clear();
  return s;
}

Rotation lut_rotation(int i, int n, double max_eccentricity_deg, double phase) {
  // Vogel: radius ∝ √((i + ½) / n), angle i times the golden angle.
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  const double r = max_eccentricity_deg * std::sqrt((i + 0.5) / n), a = i * golden + phase;
  return {r * std::cos(a), r * std::sin(a)};
}

std::optional<Eigen::Vector2d> display_point(const sim::Scene& scene, const Eigen::Vector3d& origin_in_hmd,
                                             const Eigen::Vector3d& direction_in_hmd, double wavelength_nm,
                                             std::string& why) {
  // The visual axis out through the spectacles (when worn) and the headset lens (eye side first) to
  // the display plane.
  optics::Chain lens;
  if (scene.eye.spectacles)
    lens = sim::spectacle_chain(sim::design_spectacle_lens(*scene.eye.spectacles, scene.eye.center_in_hmd,
                                                           scene.eye.apex_distance, wavelength_nm),
                                false);
  for (optics::ChainSurface c : scene.lens.optics.chain(wavelength_nm)) {
    c.frame_from_surface = scene.lens.hmd_from_lens * c.frame_from_surface;
    lens.push_back(c);
  }
  const optics::ChainTrace t = optics::trace_chain(lens, optics::Ray{origin_in_hmd, direction_in_hmd});
  if (t.status != optics::TraceStatus::kOk) {
    why = std::string("the visual axis does not pass the lens: ") + optics::to_string(t.status) + " at its " +
          lens[static_cast<std::size_t>(std::max(t.failed_surface, 0))].name + " surface";
    return std::nullopt;
  }
  const optics::Pose display_from_hmd = scene.display.hmd_from_display.inverse();
  const Eigen::Vector3d p = display_from_hmd * t.ray.origin, d = display_from_hmd.linear() * t.ray.direction;
  if (!(d.z() < 0.0)) {
    why = "the visual axis leaves the lens away from the display";
    return std::nullopt;
  }
  const Eigen::Vector3d on_panel = p + (-p.z() / d.z()) * d;
  // Display pixels: centres at integers, x to the right, y down (the panel's u, v; scene.cpp).
  const sim::Display& s = scene.display;
  return Eigen::Vector2d((on_panel.x() / s.width + 0.5) * s.width_px - 0.5,
                         (0.5 - on_panel.y() / s.height) * s.height_px - 0.5);
}

std::optional<gaze_lut::GazeLutSample> trace_gaze_sample(const sim::Scene& scene,
                                                         const LutBuildOptions& options, std::string& why) {
  sim::LabelOptions lo;
  lo.pupil_points = options.pupil_points;
  lo.glints = false;
  const sim::Labels labels = sim::compute_labels(scene, lo);
  if (!labels.pupil_ellipse) {
    why = "the pupil's edge has no path to the camera at " + std::to_string(labels.pupil_edge_unsolved) +
          " of " + std::to_string(options.pupil_points) + " points";
    return std::nullopt;
  }
  if (!scene.camera.intrinsics.contains(labels.pupil_ellipse->center)) {
    why = "the pupil centre is outside the eye-camera image";
    return std::nullopt;
  }
  const std::optional<Eigen::Vector2d> screen = display_point(
      scene, labels.cornea_center_in_hmd, labels.visual_axis, options.display_wavelength_nm, why);
  if (!screen) return std::nullopt;
  return gaze_lut::GazeLutSample{labels.pupil_ellipse->center, *screen, labels.visual_axis};
}

std::vector<std::array<std::uint32_t, 3>> delaunay_triangles(const std::vector<Eigen::Vector2d>& points) {
  if (points.size() < 3) return {};
  Eigen::Vector2d lo = points[0], hi = lo;
  for (const Eigen::Vector2d& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector2d margin = Eigen::Vector2d::Constant(1.0) + 0.1 * (hi - lo);
  cv::Subdiv2D subdiv(cv::Rect(static_cast<int>(std::floor(lo.x() - margin.x())),
                               static_cast<int>(std::floor(lo.y() - margin.y())),
                               static_cast<int>(std::ceil(hi.x() - lo.x() + 2.0 * margin.x())),
                               static_cast<int>(std::ceil(hi.y() - lo.y() + 2.0 * margin.y()))));
  // Subdiv2D works in float; its vertex ids map back to the samples (its own outer vertices map to
  // none, and the triangles on them are dropped).
  std::vector<int> sample_of_vertex;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const int v =
        subdiv.insert(cv::Point2f(static_cast<float>(points[i].x()), static_cast<float>(points[i].y())));
    if (v >= static_cast<int>(sample_of_vertex.size()))
      sample_of_vertex.resize(static_cast<std::size_t>(v) + 1, -1);
    if (sample_of_vertex[static_cast<std::size_t>(v)] < 0)
      sample_of_vertex[static_cast<std::size_t>(v)] = static_cast<int>(i);
  }
  std::vector<cv::Vec6f> list;
  subdiv.getTriangleList(list);
  std::vector<std::array<std::uint32_t, 3>> triangles;
  for (const cv::Vec6f& t : list) {
    std::array<std::uint32_t, 3> tri{};
    bool ours = true;
    for (int k = 0; k < 3 && ours; ++k) {
      int edge = 0, vertex = -1;
      const int where = subdiv.locate(cv::Point2f(t[2 * k], t[2 * k + 1]), edge, vertex);
      ours = where == cv::Subdiv2D::PTLOC_VERTEX && vertex >= 0 &&
             vertex < static_cast<int>(sample_of_vertex.size()) &&
             sample_of_vertex[static_cast<std::size_t>(vertex)] >= 0;
      if (ours)
        tri[static_cast<std::size_t>(k)] =
            static_cast<std::uint32_t>(sample_of_vertex[static_cast<std::size_t>(vertex)]);
    }
    if (!ours) continue;
    const Eigen::Vector2d a = points[tri[1]] - points[tri[0]], b = points[tri[2]] - points[tri[0]];
    const double cross = a.x() * b.y() - a.y() * b.x();
    if (cross == 0.0) continue;
    if (cross < 0.0) std::swap(tri[1], tri[2]);
    triangles.push_back(tri);
  }
  return triangles;
}

gaze_lut::GazeLut build_gaze_lut(const sim::Scene& scene, std::uint64_t headset_hash,
                                 const LutBuildOptions& options, LutBuildReport* report) {
  if (const std::string why = options.validate(); !why.empty()) throw InputError("lut build: " + why);
  const auto t0 = std::chrono::steady_clock::now();
  const int n = options.samples;
  const sim::Scene optics = without_eyelids(scene);
  std::vector<std::optional<gaze_lut::GazeLutSample>> traced(static_cast<std::size_t>(n));
  std::vector<std::string> why(static_cast<std::size_t>(n));
  tbb::parallel_for(0, n, [&](int i) {
    traced[static_cast<std::size_t>(i)] =
        trace_gaze_sample(posed(optics, lut_rotation(i, n, options.max_eccentricity_deg)), options,
                          why[static_cast<std::size_t>(i)]);
  });
  gaze_lut::GazeLut lut;
  lut.eye = scene.eye.side == "left" ? gaze_lut::LutEye::kLeft : gaze_lut::LutEye::kRight;
  lut.headset_hash = headset_hash;
  lut.wavelength_nm = scene.wavelength_nm;
  lut.camera_px = {static_cast<std::uint32_t>(scene.camera.intrinsics.width),
                   static_cast<std::uint32_t>(scene.camera.intrinsics.height)};
  lut.screen_px = {static_cast<std::uint32_t>(scene.display.width_px),
                   static_cast<std::uint32_t>(scene.display.height_px)};
  char sampling[200];
  std::snprintf(sampling, sizeof sampling,
                "%d optical-axis rotations, Vogel spiral over the disc of %.6g deg (yaw, pitch); display "
                "at %.6g nm; pupil ellipse from %d edge points",
                n, options.max_eccentricity_deg, options.display_wavelength_nm, options.pupil_points);
  lut.sampling = sampling;
  LutBuildReport local;
  local.requested = n;
  for (int i = 0; i < n; ++i) {
    if (traced[static_cast<std::size_t>(i)]) {
      lut.samples.push_back(*traced[static_cast<std::size_t>(i)]);
    } else {
      const Rotation r = lut_rotation(i, n, options.max_eccentricity_deg);
      char head[64];
      std::snprintf(head, sizeof head, "yaw %.2f deg, pitch %.2f deg: ", r.yaw_deg, r.pitch_deg);
      local.dropped.push_back(head + why[static_cast<std::size_t>(i)]);
    }
  }
  local.kept = static_cast<int>(lut.samples.size());
  if (lut.samples.size() < 3)
    throw InputError("lut build: only " + std::to_string(lut.samples.size()) + " of " + std::to_string(n) +
                     " rotations give a pupil and a display point" +
                     (local.dropped.empty() ? std::string() : "; e.g. " + local.dropped.front()));
  std::vector<Eigen::Vector2d> centres;
  for (const gaze_lut::GazeLutSample& s : lut.samples) centres.push_back(s.pupil_px);
  lut.triangles = delaunay_triangles(centres);
  local.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = local;
  return lut;
}

LutCheck check_gaze_lut(const sim::Scene& scene, const gaze_lut::GazeLutIndex& lut,
                        const LutBuildOptions& options, int count) {
  if (const std::string why = options.validate(); !why.empty()) throw InputError("lut check: " + why);
  if (count < 1) throw InputError("lut check: the number of held-out rotations must be at least 1");
  const sim::Scene optics = without_eyelids(scene);
  std::vector<std::optional<LutCheckPoint>> traced(static_cast<std::size_t>(count));
  tbb::parallel_for(0, count, [&](int i) {
    const Rotation r = lut_rotation(i, count, options.max_eccentricity_deg, 1.0);
    std::string why;
    const std::optional<gaze_lut::GazeLutSample> truth = trace_gaze_sample(posed(optics, r), options, why);
    if (!truth) return;
    const gaze_lut::GazeLutIndex::Result q = lut.query(truth->pupil_px);
    LutCheckPoint p;
    p.rotation = r;
    p.pupil_px = truth->pupil_px;
    p.inside = q.inside;
    p.screen_error_px = (q.screen_px - truth->screen_px).norm();
    p.view_error_deg =
        std::atan2(q.view.cross(truth->view).norm(), q.view.dot(truth->view)) * 180.0 / std::numbers::pi;
    traced[static_cast<std::size_t>(i)] = p;
  });
  LutCheck c;
  std::vector<double> deg, px;
  for (const auto& p : traced) {
    if (!p) {
      ++c.untraceable;
      continue;
    }
    c.points.push_back(*p);
    if (!p->inside) {
      ++c.outside;
      continue;
    }
    deg.push_back(p->view_error_deg);
    px.push_back(p->screen_error_px);
  }
  std::sort(deg.begin(), deg.end());
  std::sort(px.begin(), px.end());
  c.median_deg = detail::rank_quantile(deg, 0.5);
  c.p95_deg = detail::rank_quantile(deg, 0.95);
  c.max_deg = detail::rank_quantile(deg, 1.0);
  c.median_px = detail::rank_quantile(px, 0.5);
  c.max_px = detail::rank_quantile(px, 1.0);
  return c;
}

cv::Mat draw_gaze_lut(const gaze_lut::GazeLut& lut, const LutCheck* check) {
  cv::Mat rgb(static_cast<int>(lut.camera_px[1]), static_cast<int>(lut.camera_px[0]), CV_8UC3,
              cv::Scalar(0, 0, 0));
  constexpr int kShift = 4;  // sub-pixel drawing, 1/16 px
  const auto fixed = [](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(std::lround(p.x() * 16)), static_cast<int>(std::lround(p.y() * 16)));
  };
  for (const auto& t : lut.triangles)
    for (int k = 0; k < 3; ++k)
      cv::line(rgb, fixed(lut.samples[t[static_cast<std::size_t>(k)]].pupil_px),
               fixed(lut.samples[t[static_cast<std::size_t>((k + 1) % 3)]].pupil_px), cv::Scalar(90, 90, 90),
               1, cv::LINE_AA, kShift);
  for (const gaze_lut::GazeLutSample& s : lut.samples)
    cv::circle(rgb, fixed(s.pupil_px), 16, cv::Scalar(255, 255, 255), -1, cv::LINE_AA, kShift);
  if (check)
    for (const LutCheckPoint& p : check->points) {
      const double f = std::min(p.view_error_deg / 0.2, 1.0);
      const cv::Scalar colour =
          p.inside ? cv::Scalar(255.0 * f, 255.0 * (1.0 - f), 0) : cv::Scalar(40, 80, 255);
      cv::circle(rgb, fixed(p.pupil_px), 2 * 16, colour, -1, cv::LINE_AA, kShift);
    }
  return rgb;
}

}  // namespace hmd::calib
