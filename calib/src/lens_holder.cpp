#include "hmd/calib/lens_holder.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include <ceres/ceres.h>
#include <opencv2/imgproc.hpp>

#include "hmd/core/error.hpp"
#include "hmd/optics/frames.hpp"
#include "hmd/optics/interaction.hpp"
#include "hmd/calib/holder_model.hpp"
#include "hmd/tracking/image_sampling.hpp"

namespace hmd::calib {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;
constexpr double kProfileHalf = 4.0, kProfileStep = 0.25;  // px
constexpr float kMinContrast = 20.0f;                      // of 255 levels
constexpr int kMinRegion = 500, kBorder = 3, kMinPoints = 20;

struct Assigned {
  std::vector<int> inner, outer;  // indices into the edge points
  int rejected = 0;
};

/// Which circle each edge point lies on for a placement: within `tolerance` mm of its radius where the
/// ray meets the ring plane, with the gradient (towards bright) pointing into the ring within 40°.
Assigned assign(const std::vector<EdgePoint>& edges, const std::vector<std::optional<MirroredRay>>& rays,
                const ViewConstants& k, const HolderView& view, const LensPlacement& lens, double tolerance) {
  Assigned out;
  const double angles[2] = {lens.yaw, lens.pitch};
  for (size_t i = 0; i < edges.size(); ++i) {
    double rho = 0.0;
    Vec2 at = Vec2::Zero(), out_px = Vec2::Zero();
    const bool inner = rays[i] &&
                       synthesise(k, *rays[i], view.inner_radius, view.face_z, lens.vertex.data(), angles,
                                  at.data(), &rho) &&
                       std::abs(rho - view.inner_radius) < std::abs(rho - view.outer_radius);
    const double radius = inner ? view.inner_radius : view.outer_radius;
    bool ok = rays[i] && std::abs(rho - radius) < tolerance &&
              synthesise(k, *rays[i], rho, view.face_z, lens.vertex.data(), angles, at.data()) &&
              synthesise(k, *rays[i], rho + 0.05, view.face_z, lens.vertex.data(), angles, out_px.data());
    if (ok) {
      // The ring is bright outside the inner circle and inside the outer one.
      const Vec2 outward = (out_px - at).normalized();
      ok = (inner ? 1.0 : -1.0) * outward.dot(edges[i].towards_bright) > std::cos(40.0 / kDeg);
    }
    if (!ok)
      ++out.rejected;
    else
      (inner ? out.inner : out.outer).push_back(static_cast<int>(i));
  }
  return out;
}

/// The start refined by the placement on a grid round it (x, y ±6 mm, z ±3 mm, 1 mm steps) that puts
/// the most edge points within 1 mm of a circle: a user may move the holders by a few mm.
LensPlacement coarse_search(const std::vector<EdgePoint>& edges,
                            const std::vector<std::optional<MirroredRay>>& rays, const ViewConstants& k,
                            const HolderView& view, const LensPlacement& start) {
  LensPlacement best = start;
  size_t most = 0;
  for (int dz = -3; dz <= 3; ++dz)
    for (int dy = -6; dy <= 6; ++dy)
      for (int dx = -6; dx <= 6; ++dx) {
        LensPlacement p = start;
        p.vertex += Vec3(dx, dy, dz);
        const Assigned a = assign(edges, rays, k, view, p, 1.0);
        const size_t n = a.inner.size() + a.outer.size();
        if (n > most || (n == most && dx == 0 && dy == 0 && dz == 0)) {
          most = n;
          best = p;
        }
      }
  return best;
}

}  // namespace

Vec3 LensPlacement::axis() const {
  Vec3 a;
  lens_axis(yaw, pitch, a.data());
  return a;
}

optics::Pose LensPlacement::hmd_from_lens() const {
  return optics::pose_from_yaw_pitch_roll(vertex, std::numbers::pi + yaw, pitch, 0.0);
}

LensPlacement LensPlacement::from_pose(const optics::Pose& hmd_from_lens) {
  const Vec3 a = hmd_from_lens.linear().col(2);
  LensPlacement p;
  p.vertex = hmd_from_lens.translation();
  p.yaw = std::atan2(-a.x(), -a.z());
  p.pitch = std::asin(std::clamp(-a.y(), -1.0, 1.0));
  return p;
}

std::vector<EdgePoint> ring_edge_points(const cv::Mat& grey) {
  CV_Assert(grey.type() == CV_8UC1);
  cv::Mat binary;
  const double otsu = cv::threshold(grey, binary, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  cv::threshold(grey, binary, 0.5 * otsu, 255, cv::THRESH_BINARY);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(binary, labels, stats, centroids, 8, CV_32S);
  int best = 0;
  for (int i = 1; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) > (best ? stats.at<int>(best, cv::CC_STAT_AREA) : 0)) best = i;
  if (best == 0 || stats.at<int>(best, cv::CC_STAT_AREA) < kMinRegion) return {};
  const cv::Mat region = labels == best;
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(region, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  cv::Mat f, smooth, gx, gy;
  grey.convertTo(f, CV_32F);
  cv::GaussianBlur(f, smooth, cv::Size(5, 5), 1.0);
  cv::Sobel(smooth, gx, CV_32F, 1, 0);
  cv::Sobel(smooth, gy, CV_32F, 0, 1);
  const int steps = static_cast<int>(kProfileHalf / kProfileStep);
  std::vector<EdgePoint> out;
  std::vector<float> profile(2 * steps + 1);
  for (const std::vector<cv::Point>& contour : contours)
    for (size_t i = 0; i < contour.size(); i += 2) {
      const cv::Point& q = contour[i];
      if (q.x < kBorder || q.y < kBorder || q.x >= grey.cols - kBorder || q.y >= grey.rows - kBorder)
        continue;
      const Vec2 g(gx.at<float>(q), gy.at<float>(q));
      if (!(g.norm() > 1e-3)) continue;
      const Vec2 u = g.normalized(), p(q.x, q.y);
      bool inside = true;
      for (int s = -steps; s <= steps && inside; ++s) {
        const Vec2 at = p + s * kProfileStep * u;
        profile[s + steps] = tracking::bilinear(f, at.x(), at.y());
        inside = !std::isnan(profile[s + steps]);
      }
      if (!inside) continue;
      const auto [lo, hi] = std::minmax_element(profile.begin(), profile.end());
      if (*hi - *lo < kMinContrast) continue;
      const float mid = 0.5f * (*lo + *hi);
      // The midpoint crossing (dark to bright along u) nearest the contour point.
      double best_t = 1e9;
      for (int s = 0; s + 1 < static_cast<int>(profile.size()); ++s)
        if (profile[s] < mid && profile[s + 1] >= mid) {
          const double t =
              (s - steps + static_cast<double>(mid - profile[s]) / (profile[s + 1] - profile[s])) *
              kProfileStep;
          if (std::abs(t) < std::abs(best_t)) best_t = t;
        }
      if (std::abs(best_t) > kProfileHalf) continue;
      out.push_back({p + best_t * u, u});
    }
  return out;
}

std::vector<Vec2> project_ring(const HolderView& view, const LensPlacement& lens, double radius,
                               int samples) {
  const ViewConstants k(view);
  const Vec3 a = lens.axis(), c = lens.ring_center(view.face_z);
  Vec3 e1, e2;
  optics::orthonormal_basis(a, e1, e2);
  std::vector<Vec2> out;
  for (int i = 0; i < samples; ++i) {
    const double phi = 2.0 * std::numbers::pi * i / samples;
    const Vec3 p = c + radius * (std::cos(phi) * e1 + std::sin(phi) * e2);
    Vec2 px;
    if (project_mirrored(k, p.data(), px.data())) out.push_back(px);
  }
  return out;
}

LensHolderFit fit_lens_holder(const std::vector<EdgePoint>& edges, const HolderView& view,
                              const LensPlacement& start) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!(view.inner_radius > 0.0 && view.outer_radius > view.inner_radius))
    throw InputError("lens holder: the reflective ring needs 0 < inner radius < outer radius");
  const ViewConstants k(view);
  std::vector<std::optional<MirroredRay>> rays;
  rays.reserve(edges.size());
  for (const EdgePoint& e : edges) rays.push_back(mirrored_ray(view, e.pixel));

  LensHolderFit fit;
  fit.lens = coarse_search(edges, rays, k, view, start);
  double params[5] = {fit.lens.vertex.x(), fit.lens.vertex.y(), fit.lens.vertex.z(), fit.lens.yaw,
                      fit.lens.pitch};
  Assigned used;
  std::vector<double> residuals;
  for (int round = 0; round < 6; ++round) {
    const Assigned a = assign(edges, rays, k, view, fit.lens, round == 0 ? 1.0 : 0.3);
    if (round > 0 && a.inner == used.inner && a.outer == used.outer) break;
    used = a;
    if (static_cast<int>(used.inner.size()) < kMinPoints || static_cast<int>(used.outer.size()) < kMinPoints)
      throw InputError("lens holder: the reflective ring's edges were not found (" +
                       std::to_string(used.inner.size()) + " points on its inner and " +
                       std::to_string(used.outer.size()) + " on its outer circle; at least " +
                       std::to_string(kMinPoints) + " each)");
    ceres::Problem problem;
    for (const bool inner : {true, false})
      for (const int i : inner ? used.inner : used.outer) {
        auto* r = new RingEdgeResidual{&k,
                                       *rays[i],
                                       edges[i].pixel,
                                       edges[i].towards_bright,
                                       inner ? view.inner_radius : view.outer_radius,
                                       view.face_z};
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RingEdgeResidual, 1, 3, 2>(r),
                                 new ceres::HuberLoss(1.0), params, params + 3);
      }
    ceres::Solver::Options options;
    options.max_num_iterations = 100;
    options.function_tolerance = 1e-12;
    options.parameter_tolerance = 1e-12;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    fit.syntheses +=
        (summary.num_residual_evaluations + summary.num_jacobian_evaluations) * problem.NumResidualBlocks();
    fit.lens.vertex = Vec3(params[0], params[1], params[2]);
    fit.lens.yaw = params[3];
    fit.lens.pitch = params[4];

    // Residual variance and covariance of the 5 parameters.
    double cost_sum = 0.0;
    residuals.clear();
    ceres::Problem::EvaluateOptions eval;
    eval.apply_loss_function = false;
    problem.Evaluate(eval, nullptr, &residuals, nullptr, nullptr);
    for (const double r : residuals) cost_sum += r * r;
    fit.rms_px = std::sqrt(cost_sum / static_cast<double>(residuals.size()));
    ceres::Covariance::Options cov_options;
    cov_options.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance covariance(cov_options);
    std::vector<std::pair<const double*, const double*>> blocks = {
        {params, params}, {params, params + 3}, {params + 3, params + 3}};
    Eigen::Matrix<double, 5, 5> cov = Eigen::Matrix<double, 5, 5>::Zero();
    if (covariance.Compute(blocks, &problem)) {
      double b00[9], b01[6], b11[4];
      covariance.GetCovarianceBlock(params, params, b00);
      covariance.GetCovarianceBlock(params, params + 3, b01);
      covariance.GetCovarianceBlock(params + 3, params + 3, b11);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) cov(i, j) = b00[3 * i + j];
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 2; ++j) cov(i, 3 + j) = cov(3 + j, i) = b01[2 * i + j];
      for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) cov(3 + i, 3 + j) = b11[2 * i + j];
    }
    cov *= cost_sum / static_cast<double>(std::max<size_t>(1, residuals.size() - 5));
    // The ring centre c = vertex + face_z · axis(yaw, pitch).
    Eigen::Matrix<double, 3, 5> j = Eigen::Matrix<double, 3, 5>::Zero();
    j.leftCols<3>().setIdentity();
    const double h = 1e-7;
    for (int q = 0; q < 2; ++q) {
      LensPlacement plus = fit.lens, minus = fit.lens;
      (q == 0 ? plus.yaw : plus.pitch) += h;
      (q == 0 ? minus.yaw : minus.pitch) -= h;
      j.col(3 + q) = view.face_z * (plus.axis() - minus.axis()) / (2 * h);
    }
    const Eigen::Matrix3d cov_c = j * cov * j.transpose();
    fit.vertex_sd_mm = cov.topLeftCorner<3, 3>().diagonal().cwiseSqrt();
    fit.ring_center_sd_mm = cov_c.diagonal().cwiseSqrt();
    fit.yaw_sd_deg = std::sqrt(cov(3, 3)) * kDeg;
    fit.pitch_sd_deg = std::sqrt(cov(4, 4)) * kDeg;
  }
  fit.inner_points = static_cast<int>(used.inner.size());
  fit.outer_points = static_cast<int>(used.outer.size());
  fit.rejected_points = static_cast<int>(edges.size()) - fit.inner_points - fit.outer_points;
  const double angles[2] = {fit.lens.yaw, fit.lens.pitch};
  for (int c = 0; c < 2; ++c) {
    std::vector<Vec2> measured, synthesised;
    for (const int i : c == 0 ? used.inner : used.outer) {
      Vec2 px;
      if (!synthesise(k, *rays[i], c == 0 ? view.inner_radius : view.outer_radius, view.face_z,
                      fit.lens.vertex.data(), angles, px.data()))
        continue;
      measured.push_back(edges[i].pixel);
      synthesised.push_back(px);
      (c == 0 ? fit.inner : fit.outer).push_back(edges[i]);
    }
    fit.ellipses[c] = {tracking::fit_ellipse_direct(measured), tracking::fit_ellipse_direct(synthesised)};
  }
  fit.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return fit;
}

}  // namespace hmd::calib
