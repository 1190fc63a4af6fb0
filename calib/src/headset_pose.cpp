#include "hmd/calib/headset_pose.hpp"

#include <cmath>
#include <functional>
#include <numbers>

#include <Eigen/Geometry>

#include "hmd/calib/pose_parameters.hpp"

namespace hmd::calib {
namespace {

using Vec6 = PoseParameters;
constexpr double kDeg = 180.0 / std::numbers::pi;

/// Central-difference Jacobian of f at x0; steps of 1e-7 (rad or mm), where f is smooth and of order
/// one, so truncation and rounding both stay near 1e-8 relative.
template <int M>
Eigen::Matrix<double, M, 6> jacobian(const std::function<Eigen::Matrix<double, M, 1>(const Vec6&)>& f,
                                     const Vec6& x0) {
  Eigen::Matrix<double, M, 6> j;
  for (int i = 0; i < 6; ++i) {
    Vec6 h = Vec6::Zero();
    h(i) = 1e-7;
    j.col(i) = (f(x0 + h) - f(x0 - h)) / 2e-7;
  }
  return j;
}

}  // namespace

CameraPose camera_pose_from_display(const optics::Camera& camera,
                                    const std::vector<std::vector<Vec2>>& frames,
                                    const sim::PlanarTarget& target, const optics::Pose& hmd_from_target,
                                    const Mat9& intrinsics_covariance) {
  CameraPose out;
  out.fit = estimate_target_pose(camera, frames, target, intrinsics_covariance);
  out.hmd_from_camera = hmd_from_target * out.fit.camera_from_target.inverse();
  const std::function<Vec6(const Vec6&)> delta = [&](const Vec6& theta) {
    return parameters_of(out.hmd_from_camera.inverse() * hmd_from_target *
                         pose_from_parameters(theta).inverse());
  };
  const Mat6 j = jacobian<6>(delta, parameters_of(out.fit.camera_from_target));
  out.covariance = j * out.fit.covariance * j.transpose();
  for (int i = 0; i < 3; ++i) out.rotation_sd_deg(i) = std::sqrt(out.covariance(i, i)) * kDeg;
  // The centre moves by R δt in the HMD frame for a camera-frame δt.
  const Eigen::Matrix3d r = out.hmd_from_camera.linear();
  const Eigen::Matrix3d position_cov = r * out.covariance.block<3, 3>(3, 3) * r.transpose();
  for (int i = 0; i < 3; ++i) out.position_sd_mm(i) = std::sqrt(position_cov(i, i));
  return out;
}

MirrorPose mirror_pose_from_target(const optics::Camera& camera, const optics::Pose& hmd_from_camera,
                                   const Mat6& camera_covariance,
                                   const std::vector<std::vector<Vec2>>& frames,
                                   const sim::PlanarTarget& target, const optics::Pose& mirror_from_target,
                                   const Mat9& intrinsics_covariance) {
  using Vec5 = Eigen::Matrix<double, 5, 1>;
  MirrorPose out;
  out.fit = estimate_target_pose(camera, frames, target, intrinsics_covariance);
  const optics::Pose target_from_mirror = mirror_from_target.inverse();
  // The reported values (centre mm, tilt and roll deg) of a camera perturbation δ and PnP parameters θ.
  const auto values = [&](const Vec6& camera_delta, const Vec6& theta) {
    const optics::Pose m = hmd_from_camera * pose_from_parameters(camera_delta) *
                           pose_from_parameters(theta) * target_from_mirror;
    const Vec3 n = m.linear().col(2);
    Vec5 v;
    v << m.translation(), std::atan2(n.x(), n.z()) * kDeg, std::asin(std::clamp(n.y(), -1.0, 1.0)) * kDeg;
    return v;
  };
  const Vec6 theta = parameters_of(out.fit.camera_from_target);
  const Vec5 v = values(Vec6::Zero(), theta);
  out.hmd_from_mirror = hmd_from_camera * out.fit.camera_from_target * target_from_mirror;
  out.tilt_deg = v(3);
  out.roll_deg = v(4);
  const Eigen::Matrix<double, 5, 6> j_camera =
      jacobian<5>([&](const Vec6& d) { return values(d, theta); }, Vec6::Zero());
  const Eigen::Matrix<double, 5, 6> j_pnp =
      jacobian<5>([&](const Vec6& t) { return values(Vec6::Zero(), t); }, theta);
  const Eigen::Matrix<double, 5, 5> cov =
      j_camera * camera_covariance * j_camera.transpose() + j_pnp * out.fit.covariance * j_pnp.transpose();
  for (int i = 0; i < 3; ++i) out.center_sd_mm(i) = std::sqrt(cov(i, i));
  out.tilt_sd_deg = std::sqrt(cov(3, 3));
  out.roll_sd_deg = std::sqrt(cov(4, 4));
  return out;
}

}  // namespace hmd::calib
