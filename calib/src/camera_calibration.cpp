#include "hmd/calib/camera_calibration.hpp"

#include <chrono>
#include <cmath>
#include <numbers>

#include <ceres/ceres.h>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "hmd/calib/camera_model.hpp"
#include "hmd/core/error.hpp"
#include "hmd/calib/pose_parameters.hpp"

namespace hmd::calib {
namespace {

using Mat3 = Eigen::Matrix3d;

/// OpenCV may start a checkerboard's corner list at either end (a 180° turn of the grid) and, for a
/// mirrored view of the list, run the rows the other way. Put it in features() order: the grid's
/// handedness as the camera sees the printed side, then the black square diagonally before corner 0.
void order_like_the_target(std::vector<Vec2>& p, const sim::PlanarTarget& target, const cv::Mat& grey) {
  const int c = target.columns, r = target.rows;
  const auto at = [&](int i, int j) -> Vec2& { return p[static_cast<size_t>(j) * c + i]; };
  const Vec2 u = at(1, 0) - at(0, 0), v = at(0, 1) - at(0, 0);
  if (u.x() * v.y() - u.y() * v.x() < 0.0)  // mirrored: run each column the other way
    for (int j = 0; j < r / 2; ++j)
      for (int i = 0; i < c; ++i) std::swap(at(i, j), at(i, r - 1 - j));
  if (target.kind != sim::PlanarTarget::Kind::checkerboard) return;
  const auto diagonal_level = [&](const Vec2& corner, const Vec2& inwards) {
    const Vec2 q = corner - 0.5 * inwards;
    const int x = std::clamp(static_cast<int>(std::lround(q.x())), 0, grey.cols - 1);
    const int y = std::clamp(static_cast<int>(std::lround(q.y())), 0, grey.rows - 1);
    return grey.at<std::uint8_t>(y, x);
  };
  const int first = diagonal_level(at(0, 0), at(1, 1) - at(0, 0));
  const int last = diagonal_level(at(c - 1, r - 1), at(c - 2, r - 2) - at(c - 1, r - 1));
  if (first > last) std::reverse(p.begin(), p.end());  // corner 0 is the one by a black square
}

/// Homography (target x, y in mm → pixels) of one view.
Mat3 view_homography(const std::vector<Vec2>& pixels, const std::vector<optics::Vec3>& features) {
  std::vector<cv::Point2d> src, dst;
  for (size_t k = 0; k < pixels.size(); ++k) {
    src.emplace_back(features[k].x(), features[k].y());
    dst.emplace_back(pixels[k].x(), pixels[k].y());
  }
  const cv::Mat h = cv::findHomography(src, dst, 0);
  if (h.empty()) throw InputError("calibrate camera: a view's features do not determine a homography");
  Mat3 out;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out(i, j) = h.at<double>(i, j);
  return out;
}

/// Zhang's closed form (2000) for zero skew: B = K⁻ᵀK⁻¹ from hᵢᵀBhⱼ constraints, on pixel coordinates
/// scaled to about ±1 for conditioning.
Mat3 closed_form_intrinsics(const std::vector<Mat3>& homographies, int width, int height) {
  const double s = 2.0 / (width + height);
  Mat3 n;
  n << s, 0, -0.5 * s * width, 0, s, -0.5 * s * height, 0, 0, 1;
  Eigen::MatrixXd v(2 * homographies.size() + 1, 6);
  const auto row = [](const Mat3& h, int i, int j) {
    Eigen::Matrix<double, 1, 6> r;
    r << h(0, i) * h(0, j), h(0, i) * h(1, j) + h(1, i) * h(0, j), h(1, i) * h(1, j),
        h(2, i) * h(0, j) + h(0, i) * h(2, j), h(2, i) * h(1, j) + h(1, i) * h(2, j), h(2, i) * h(2, j);
    return r;
  };
  for (size_t k = 0; k < homographies.size(); ++k) {
    Mat3 h = n * homographies[k];
    h /= h.norm();
    v.row(2 * k) = row(h, 0, 1);
    v.row(2 * k + 1) = row(h, 0, 0) - row(h, 1, 1);
  }
  v.row(v.rows() - 1) << 0, 1, 0, 0, 0, 0;  // zero skew
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(v, Eigen::ComputeFullV);
  Eigen::Matrix<double, 6, 1> b = svd.matrixV().col(5);
  if (b(0) < 0) b = -b;
  const double b11 = b(0), b12 = b(1), b22 = b(2), b13 = b(3), b23 = b(4), b33 = b(5);
  const double den = b11 * b22 - b12 * b12;
  const double v0 = (b12 * b13 - b11 * b23) / den;
  const double lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
  const double alpha = std::sqrt(lambda / b11), beta = std::sqrt(lambda * b11 / den);
  const double u0 = -b13 * alpha * alpha / lambda;
  if (!(std::isfinite(alpha) && std::isfinite(beta) && alpha > 0 && beta > 0))
    throw InputError(
        "calibrate camera: the views do not determine the focal length (tilt the target "
        "between views; views parallel to the image plane are degenerate)");
  Mat3 k_scaled;
  k_scaled << alpha, 0, u0, 0, beta, v0, 0, 0, 1;
  return n.inverse() * k_scaled;
}

/// A view's pose from its homography and K (Zhang §3.1), made a rotation by SVD.
optics::Pose pose_from_homography(const Mat3& k, const Mat3& h) {
  const Mat3 m = k.inverse() * h;
  double lambda = 1.0 / m.col(0).norm();
  if (m(2, 2) * lambda < 0) lambda = -lambda;  // the target lies in front of the camera
  Mat3 r;
  r.col(0) = lambda * m.col(0);
  r.col(1) = lambda * m.col(1);
  r.col(2) = r.col(0).cross(r.col(1));
  const Eigen::JacobiSVD<Mat3> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  optics::Pose pose = optics::Pose::Identity();
  pose.linear() = svd.matrixU() * svd.matrixV().transpose();
  pose.translation() = lambda * m.col(2);
  return pose;
}

std::array<double, 6> pose_parameters(const optics::Pose& pose) {
  std::array<double, 6> out{};
  PoseParameters::Map(out.data()) = parameters_of(pose);
  return out;
}

optics::Pose pose_of(const std::array<double, 6>& q) {
  return pose_from_parameters(PoseParameters(q.data()));
}

/// Under perspective (and distortion) a dot's image centroid, which the detector measures, is not
/// the image of its centre: the shift (centroid − image of the centre, px), from the area centroid of
/// its rim's 64-gon in the image (its error against the true curve is O(1/64²) of the shift).
Vec2 centroid_shift(const optics::Camera& camera, const optics::Pose& camera_from_target,
                    const optics::Vec3& centre, double radius) {
  constexpr int kSides = 64;
  std::array<Vec2, kSides> rim;
  for (int k = 0; k < kSides; ++k) {
    const double phi = 2.0 * std::numbers::pi * k / kSides;
    const std::optional<Vec2> p = camera.project(
        camera_from_target * (centre + radius * optics::Vec3(std::cos(phi), std::sin(phi), 0.0)));
    if (!p) return Vec2::Zero();
    rim[k] = *p;
  }
  double area = 0.0;
  Vec2 sum = Vec2::Zero();
  for (int k = 0; k < kSides; ++k) {
    const Vec2& a = rim[k];
    const Vec2& b = rim[(k + 1) % kSides];
    const double cross = a.x() * b.y() - b.x() * a.y();
    area += cross;
    sum += cross * (a + b);
  }
  const std::optional<Vec2> c = camera.project(camera_from_target * centre);
  return c && area != 0.0 ? Vec2(sum / (3.0 * area) - *c) : Vec2::Zero();
}

/// The observations with each dot's centroid shift taken out (circle grids; checkerboard corners are
/// points and have none).
std::vector<Vec2> without_centroid_shift(const std::vector<Vec2>& observed, const optics::Camera& camera,
                                         const optics::Pose& camera_from_target,
                                         const sim::PlanarTarget& target) {
  if (target.kind != sim::PlanarTarget::Kind::circles) return observed;
  const std::vector<optics::Vec3> features = target.features();
  std::vector<Vec2> out = observed;
  for (size_t f = 0; f < features.size(); ++f)
    out[f] -= centroid_shift(camera, camera_from_target, features[f], target.circle_radius);
  return out;
}

optics::Camera camera_of(const std::array<double, 9>& q, int width, int height) {
  optics::Camera c;
  c.width = width;
  c.height = height;
  c.fx = q[0];
  c.fy = q[1];
  c.cx = q[2];
  c.cy = q[3];
  c.distortion = {q[4], q[5], q[6], q[7], q[8]};
  return c;
}

}  // namespace

std::optional<std::vector<Vec2>> detect_target(const cv::Mat& grey, const sim::PlanarTarget& target) {
  CV_Assert(grey.type() == CV_8UC1);
  const cv::Size size(target.columns, target.rows);
  std::vector<cv::Point2f> found;
  if (target.kind == sim::PlanarTarget::Kind::checkerboard) {
    if (!cv::findChessboardCorners(grey, size, found,
                                   cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
      return std::nullopt;
    // The refinement window: half the shortest corner spacing, at most 11 px (a square's side is one
    // spacing, and the window must stay inside the two squares meeting at the corner).
    double spacing = 1e9;
    for (int j = 0; j < target.rows; ++j)
      for (int i = 0; i + 1 < target.columns; ++i)
        spacing = std::min<double>(
            spacing, cv::norm(found[j * target.columns + i + 1] - found[j * target.columns + i]));
    const int half = std::clamp(static_cast<int>(0.4 * spacing), 2, 11);
    cv::cornerSubPix(grey, found, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  } else if (!cv::findCirclesGrid(grey, size, found, cv::CALIB_CB_SYMMETRIC_GRID)) {
    return std::nullopt;
  }
  std::vector<Vec2> out;
  for (const cv::Point2f& p : found) out.emplace_back(p.x, p.y);
  order_like_the_target(out, target, grey);
  return out;
}

std::string CameraCalibrationOptions::validate() const {
  if (max_iterations < 1) return "max_iterations must be >= 1";
  return "";
}

std::vector<Vec2> reproject(const optics::Camera& camera, const optics::Pose& camera_from_target,
                            const sim::PlanarTarget& target) {
  std::vector<Vec2> out;
  for (const optics::Vec3& f : target.features()) {
    const std::optional<Vec2> px = camera.project(camera_from_target * f);
    out.push_back(px ? *px : Vec2::Constant(std::nan("")));
    if (target.kind == sim::PlanarTarget::Kind::circles)
      out.back() += centroid_shift(camera, camera_from_target, f, target.circle_radius);
  }
  return out;
}

TargetPose estimate_target_pose(const optics::Camera& camera, const std::vector<std::vector<Vec2>>& frames,
                                const sim::PlanarTarget& target, const Mat9& intrinsics_covariance) {
  const std::vector<optics::Vec3> features = target.features();
  if (frames.empty()) throw InputError("the target was found in no frame");
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (const optics::Vec3& f : features) object.emplace_back(f.x(), f.y(), f.z());
  for (const Vec2& p : frames[0]) image.emplace_back(p.x(), p.y());
  const cv::Matx33d k(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  const optics::Distortion& d = camera.distortion;
  const std::vector<double> dist = {d.k1, d.k2, d.p1, d.p2, d.k3};  // OpenCV's order
  cv::Vec3d rvec, tvec;
  if (!cv::solvePnP(object, image, k, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE))
    throw InputError("the target's pose cannot be solved from its features");
  std::array<double, 9> intrinsics = intrinsics_array(camera);
  std::array<double, 6> pose = {rvec[0], rvec[1], rvec[2], tvec[0], tvec[1], tvec[2]};
  ceres::Problem problem;
  std::vector<ReprojectionResidual*> residuals;
  for (const std::vector<Vec2>& frame : frames)
    for (size_t f = 0; f < features.size(); ++f) {
      residuals.push_back(new ReprojectionResidual{{features[f].x(), features[f].y(), features[f].z()},
                                                   {frame[f].x(), frame[f].y()}});
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 9, 6>(residuals.back()), nullptr,
          intrinsics.data(), pose.data());
    }
  problem.SetParameterBlockConstant(intrinsics.data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.function_tolerance = options.parameter_tolerance = options.gradient_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  // Three times for circle grids: then with each dot's centroid shift at the last pose taken out.
  for (int pass = 0; pass < (target.kind == sim::PlanarTarget::Kind::circles ? 3 : 1); ++pass) {
    if (pass > 0) {
      size_t next = 0;
      for (const std::vector<Vec2>& frame : frames)
        for (const Vec2& p : without_centroid_shift(frame, camera, pose_of(pose), target)) {
          residuals[next]->observed[0] = p.x();
          residuals[next++]->observed[1] = p.y();
        }
    }
    ceres::Solve(options, &problem, &summary);
    if (!summary.IsSolutionUsable())
      throw InputError("the target's pose did not converge (" + summary.message + ")");
  }
  TargetPose out;
  out.camera_from_target = pose_of(pose);
  out.features = static_cast<int>(frames.size() * features.size());
  out.rms_px = std::sqrt(2.0 * summary.final_cost / out.features);
  ceres::Covariance::Options cov_options;
  cov_options.algorithm_type = ceres::DENSE_SVD;
  ceres::Covariance covariance(cov_options);
  const std::vector<std::pair<const double*, const double*>> blocks = {{pose.data(), pose.data()}};
  if (covariance.Compute(blocks, &problem)) {
    Eigen::Matrix<double, 6, 6, Eigen::RowMajor> c;
    covariance.GetCovarianceBlock(pose.data(), pose.data(), c.data());
    // Frames of one static view repeat its rendering and geometry errors, so only their noise averages
    // out: the covariance is taken for one frame's worth of features (conservative by up to √frames).
    out.covariance = static_cast<double>(frames.size()) *
                     (2.0 * summary.final_cost / std::max(1, 2 * out.features - 6)) * c;
  }
  if (!intrinsics_covariance.isZero()) {
    // The pose's sensitivity to the intrinsics at the solution: −(JₚᵀJₚ)⁻¹ JₚᵀJₖ, Jacobians of every
    // residual with respect to the pose (p) and the intrinsics (k).
    Eigen::Matrix<double, 6, 6> jtj_p = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 9> jtj_k = Eigen::Matrix<double, 6, 9>::Zero();
    for (ReprojectionResidual* r : residuals) {
      const ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 9, 6> cost(new ReprojectionResidual(*r));
      const double* params[2] = {intrinsics.data(), pose.data()};
      double e[2];
      Eigen::Matrix<double, 2, 9, Eigen::RowMajor> jk;
      Eigen::Matrix<double, 2, 6, Eigen::RowMajor> jp;
      double* jacobians[2] = {jk.data(), jp.data()};
      cost.Evaluate(params, e, jacobians);
      jtj_p += jp.transpose() * jp;
      jtj_k += jp.transpose() * jk;
    }
    const Eigen::Matrix<double, 6, 9> a = -jtj_p.ldlt().solve(jtj_k);
    out.covariance += a * intrinsics_covariance * a.transpose();
  }
  return out;
}

CameraCalibration calibrate_camera(const std::vector<std::vector<Vec2>>& views,
                                   const sim::PlanarTarget& target, int width, int height,
                                   const CameraCalibrationOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (const std::string why = options.validate(); !why.empty()) throw InputError("calibrate camera: " + why);
  if (views.size() < 3)
    throw InputError("calibrate camera: the target was found in " + std::to_string(views.size()) +
                     " views; at least 3 are needed");
  const std::vector<optics::Vec3> features = target.features();
  std::vector<Mat3> homographies;
  for (const std::vector<Vec2>& v : views) {
    if (v.size() != features.size()) throw InputError("calibrate camera: a view has the wrong feature count");
    homographies.push_back(view_homography(v, features));
  }
  const Mat3 k = closed_form_intrinsics(homographies, width, height);

  CameraCalibration out;
  out.initial_fx = k(0, 0);
  out.initial_fy = k(1, 1);
  std::array<double, 9> intrinsics = {k(0, 0), k(1, 1), k(0, 2), k(1, 2), 0, 0, 0, 0, 0};
  std::vector<std::array<double, 6>> poses;
  for (const Mat3& h : homographies) poses.push_back(pose_parameters(pose_from_homography(k, h)));

  ceres::Problem problem;
  std::vector<std::vector<ReprojectionResidual*>> residuals(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    for (size_t f = 0; f < features.size(); ++f) {
      residuals[v].push_back(new ReprojectionResidual{{features[f].x(), features[f].y(), features[f].z()},
                                                      {views[v][f].x(), views[v][f].y()}});
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 9, 6>(residuals[v].back()), nullptr,
          intrinsics.data(), poses[v].data());
    }
  }
  std::vector<int> fixed;
  if (!options.k3) fixed.push_back(6);
  if (!options.tangential) fixed.insert(fixed.end(), {7, 8});
  if (!fixed.empty()) problem.SetManifold(intrinsics.data(), new ceres::SubsetManifold(9, fixed));

  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = 1e-12;
  solver.parameter_tolerance = 1e-12;
  solver.gradient_tolerance = 1e-12;
  solver.num_threads = 1;
  ceres::Solver::Summary summary;
  // Three times for circle grids: then with each dot's centroid shift at the last solution taken out
  // of its observation (the shift is second order in the parameters' error, so two rounds settle it).
  std::vector<std::vector<Vec2>> observed = views;
  for (int pass = 0; pass < (target.kind == sim::PlanarTarget::Kind::circles ? 3 : 1); ++pass) {
    if (pass > 0)
      for (size_t v = 0; v < views.size(); ++v) {
        observed[v] =
            without_centroid_shift(views[v], camera_of(intrinsics, width, height), pose_of(poses[v]), target);
        for (size_t f = 0; f < features.size(); ++f) {
          residuals[v][f]->observed[0] = observed[v][f].x();
          residuals[v][f]->observed[1] = observed[v][f].y();
        }
      }
    ceres::Solve(solver, &problem, &summary);
    if (!summary.IsSolutionUsable() || summary.termination_type == ceres::NO_CONVERGENCE)
      throw InputError("calibrate camera: the solve did not converge (" + summary.message + ")");
    out.iterations += static_cast<int>(summary.iterations.size());
  }

  out.camera = camera_of(intrinsics, width, height);

  double total = 0.0;
  for (size_t v = 0; v < views.size(); ++v) {
    out.camera_from_target.push_back(pose_of(poses[v]));
    double sum = 0.0;
    for (size_t f = 0; f < features.size(); ++f) {
      double pixel[2];
      project_target_point(intrinsics.data(), poses[v].data(), features[f].data(), pixel);
      sum += (Vec2(pixel[0], pixel[1]) - observed[v][f]).squaredNorm();
    }
    total += sum;
    out.view_rms_px.push_back(std::sqrt(sum / static_cast<double>(features.size())));
  }
  const double observations = static_cast<double>(views.size() * features.size());
  out.rms_px = std::sqrt(total / observations);

  // Covariance of the intrinsics: (JᵀJ)⁻¹ scaled by the residual variance σ² = SSR / (2N − p).
  ceres::Covariance::Options cov_options;
  cov_options.algorithm_type = ceres::DENSE_SVD;
  ceres::Covariance covariance(cov_options);
  const std::vector<std::pair<const double*, const double*>> blocks = {
      {intrinsics.data(), intrinsics.data()}};
  const double parameters = 9.0 - static_cast<double>(fixed.size()) + 6.0 * static_cast<double>(views.size());
  if (covariance.Compute(blocks, &problem)) {
    Eigen::Matrix<double, 9, 9, Eigen::RowMajor> c;
    covariance.GetCovarianceBlock(intrinsics.data(), intrinsics.data(), c.data());
    const double sigma2 = total / std::max(1.0, 2.0 * observations - parameters);
    out.covariance = sigma2 * c;
    for (int i = 0; i < 9; ++i) out.stddev[i] = std::sqrt(std::max(0.0, out.covariance(i, i)));
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace hmd::calib
