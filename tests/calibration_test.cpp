// Headset calibration, step 1: the eye camera's intrinsics (calib/camera_calibration.hpp) and the
// target captures that feed it (sim/target_capture.hpp).
#include <cmath>
#include <filesystem>
#include <limits>

#include <ceres/ceres.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "hmd/calib/camera_model.hpp"
#include "hmd/calib/holder_model.hpp"
#include "hmd/calib/camera_calibration.hpp"
#include "hmd/tracking/eye_image.hpp"
#include "hmd/calib/headset_pose.hpp"
#include "hmd/calib/lens_holder.hpp"
#include "hmd/calib/lens_ior.hpp"
#include "hmd/calib/lens_profile.hpp"
#include "hmd/sim/calibrated_scene.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/sim/point_cloud.hpp"
#include "hmd/core/random.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/system_file.hpp"
#include "test_support.hpp"

namespace hmd {
namespace {

using calib::Vec2;

sim::PlanarTarget checkerboard() {
  sim::PlanarTarget t;
  t.kind = sim::PlanarTarget::Kind::checkerboard;
  t.columns = 13;
  t.rows = 8;
  t.pitch = 3.0;
  return t;
}

/// A camera unlike the bundled headset's (which has no distortion and a centred principal point).
sim::EyeCamera perturbed_camera() {
  sim::EyeCamera c;
  c.intrinsics = optics::Camera::from_diagonal_fov(640, 480, 58.0 * std::numbers::pi / 180.0);
  c.intrinsics.fy *= 1.002;
  c.intrinsics.cx = 327.3;
  c.intrinsics.cy = 233.8;
  c.intrinsics.distortion = {-0.18, 0.11, 0.0, 0.0012, -0.0008};
  return c;
}

cv::Mat grey8(const sim::SensorImage& img) {
  cv::Mat m(img.height, img.width, CV_8UC1);
  for (size_t i = 0; i < img.dn.size(); ++i) m.data[i] = static_cast<std::uint8_t>(img.dn[i]);
  return m;
}

TEST(CameraCalibration, TheTemplatedProjectionIsTheCameraModel) {
  const optics::Camera cam = perturbed_camera().intrinsics;
  const double intrinsics[9] = {cam.fx, cam.fy, cam.cx, cam.cy, -0.18, 0.11, 0.0, 0.0012, -0.0008};
  const double pose[6] = {0.3, -0.2, 0.1, 4.0, -3.0, 70.0};
  const optics::Pose camera_from_target =
      Eigen::Translation3d(4.0, -3.0, 70.0) *
      Eigen::AngleAxisd(std::sqrt(0.14), optics::Vec3(0.3, -0.2, 0.1).normalized());
  core::Rng rng(5, 0);
  for (int k = 0; k < 50; ++k) {
    const double p[3] = {40.0 * rng.uniform() - 20.0, 40.0 * rng.uniform() - 20.0, 0.0};
    double pixel[2];
    ASSERT_TRUE(calib::project_target_point(intrinsics, pose, p, pixel));
    const std::optional<Vec2> want = cam.project(camera_from_target * optics::Vec3(p[0], p[1], p[2]));
    ASSERT_TRUE(want);
    EXPECT_NEAR(pixel[0], want->x(), 1e-9);
    EXPECT_NEAR(pixel[1], want->y(), 1e-9);
  }
}

TEST(CameraCalibration, AutomaticDerivativesMatchFiniteDifferences) {
  calib::ReprojectionResidual residual{{7.0, -4.0, 0.0}, {300.0, 250.0}};
  ceres::AutoDiffCostFunction<calib::ReprojectionResidual, 2, 9, 6> cost(
      new calib::ReprojectionResidual(residual));
  double intrinsics[9] = {760.0, 758.0, 322.0, 241.0, -0.18, 0.11, 0.05, 0.0012, -0.0008};
  double pose[6] = {0.3, -0.2, 0.1, 4.0, -3.0, 70.0};
  double* params[2] = {intrinsics, pose};
  double r[2], j0[18], j1[12];
  double* jacobians[2] = {j0, j1};
  ASSERT_TRUE(cost.Evaluate(params, r, jacobians));
  // Central differences, step 1e-6 of each parameter's scale: truncation O(h²) and rounding
  // O(ε/h) both stay below 1e-6 relative; the tolerance is 1e-5 of the derivative's scale.
  for (int block = 0; block < 2; ++block) {
    double* x = params[block];
    const int n = block == 0 ? 9 : 6;
    for (int i = 0; i < n; ++i) {
      const double h = 1e-6 * std::max(1.0, std::abs(x[i]));
      const double keep = x[i];
      double rp[2], rm[2];
      x[i] = keep + h;
      residual(intrinsics, pose, rp);
      x[i] = keep - h;
      residual(intrinsics, pose, rm);
      x[i] = keep;
      for (int k = 0; k < 2; ++k) {
        const double fd = (rp[k] - rm[k]) / (2 * h);
        const double ad = jacobians[block][k * n + i];
        EXPECT_NEAR(ad, fd, 1e-5 * std::max(1.0, std::abs(fd))) << "block " << block << " param " << i;
      }
    }
  }
}

/// Noise-free features: the target's exact projections in `count` calibration views.
std::vector<std::vector<Vec2>> exact_views(const optics::Camera& camera, const sim::PlanarTarget& target,
                                           int count, std::uint64_t seed) {
  std::vector<std::vector<Vec2>> views;
  for (const optics::Pose& pose : sim::calibration_views(camera, target, count, seed))
    views.push_back(calib::reproject(camera, pose, target));
  return views;
}

TEST(CameraCalibration, ExactFeaturesGiveTheExactCamera) {
  // Noise-free projections: the closed form plus Ceres must return the camera to solver precision.
  const sim::EyeCamera cam = perturbed_camera();
  const sim::PlanarTarget target;
  std::vector<std::vector<Vec2>> views = exact_views(cam.intrinsics, target, 12, 3);
  calib::CameraCalibrationOptions options;
  const calib::CameraCalibration c = calib::calibrate_camera(views, target, 640, 480, options);
  EXPECT_LT(c.rms_px, 1e-6);
  EXPECT_NEAR(c.camera.fx, cam.intrinsics.fx, 1e-5);
  EXPECT_NEAR(c.camera.fy, cam.intrinsics.fy, 1e-5);
  EXPECT_NEAR(c.camera.cx, cam.intrinsics.cx, 1e-5);
  EXPECT_NEAR(c.camera.cy, cam.intrinsics.cy, 1e-5);
  EXPECT_NEAR(c.camera.distortion.k1, -0.18, 1e-7);
  EXPECT_NEAR(c.camera.distortion.p2, -0.0008, 1e-9);
  // Without distortion in the data, Zhang's closed form alone is exact.
  sim::EyeCamera pinhole = cam;
  pinhole.intrinsics.distortion = {};
  views = exact_views(pinhole.intrinsics, checkerboard(), 5, 4);  // corners: dot centroids fit no homography
  const calib::CameraCalibration p = calib::calibrate_camera(views, checkerboard(), 640, 480, options);
  EXPECT_NEAR(p.initial_fx, pinhole.intrinsics.fx, 1e-6 * pinhole.intrinsics.fx);
  EXPECT_NEAR(p.initial_fy, pinhole.intrinsics.fy, 1e-6 * pinhole.intrinsics.fy);
}

TEST(CameraCalibration, DetectionReturnsTheTargetsOrderWhateverTheTurn) {
  const sim::EyeCamera cam = perturbed_camera();
  const sim::PlanarTarget target = checkerboard();
  const std::array<double, 4> e = target.extent();
  const optics::Vec3 centre(0.5 * (e[0] + e[1]), 0.5 * (e[2] + e[3]), 0.0);
  for (const double turn_deg : {0.0, 180.0, 90.0}) {
    // The board square-on at 75 mm, turned about its centre; a 90° turn puts the long side vertical.
    optics::Pose pose = optics::Pose::Identity();
    pose.linear() =
        Eigen::AngleAxisd(turn_deg * std::numbers::pi / 180.0, optics::Vec3::UnitZ()).toRotationMatrix() *
        Eigen::AngleAxisd(0.3, optics::Vec3::UnitX()).toRotationMatrix();
    pose.translation() = optics::Vec3(0, 0, 75.0) - pose.linear() * centre;
    const cv::Mat grey = grey8(sim::capture_target(cam, 830.0, target, pose, 7));
    const std::optional<std::vector<Vec2>> found = calib::detect_target(grey, target);
    ASSERT_TRUE(found) << turn_deg;
    const std::vector<Vec2> want = calib::reproject(cam.intrinsics, pose, target);
    double worst = 0.0;
    for (size_t k = 0; k < want.size(); ++k) worst = std::max(worst, ((*found)[k] - want[k]).norm());
    // Corner noise here is about 0.06 px RMS (8-bit sensor, shot and read noise); 0.3 px is a
    // 5σ bound that a wrong order (one pitch, > 30 px) cannot meet.
    EXPECT_LT(worst, 0.3) << "turn " << turn_deg;
  }
  EXPECT_FALSE(calib::detect_target(cv::Mat::zeros(480, 640, CV_8UC1), target));
}

/// Renders a capture set of a non-default camera and calibrates from the images alone.
calib::CameraCalibration calibrate_rendered(const sim::EyeCamera& cam, const sim::PlanarTarget& target,
                                            int views, std::uint64_t seed, int* used) {
  std::vector<std::vector<Vec2>> found;
  for (const optics::Pose& pose : sim::calibration_views(cam.intrinsics, target, views, seed)) {
    const cv::Mat grey = grey8(sim::capture_target(cam, 830.0, target, pose, seed * 100 + found.size()));
    if (std::optional<std::vector<Vec2>> f = calib::detect_target(grey, target)) found.push_back(*f);
  }
  *used = static_cast<int>(found.size());
  return calib::calibrate_camera(found, target, 640, 480);
}

/// The covariance's 1σ must be honest: each error within 4σ (a 4σ excursion has odds of 6e-5).
void expect_honest_uncertainty(const calib::CameraCalibration& c, const optics::Camera& truth) {
  EXPECT_LT(std::abs(c.camera.fx - truth.fx), 4 * c.stddev[0]);
  EXPECT_LT(std::abs(c.camera.fy - truth.fy), 4 * c.stddev[1]);
  EXPECT_LT(std::abs(c.camera.cx - truth.cx), 4 * c.stddev[2]);
  EXPECT_LT(std::abs(c.camera.cy - truth.cy), 4 * c.stddev[3]);
}

TEST(CameraCalibration, RenderedCirclesMeetTheGoals) {
  // The default target (an 11 × 8 circle grid) over 20 views: the issue's goals are focal length
  // within 0.2 %, principal point within 0.5 px, reprojection RMS ≤ 0.2 px.
  const sim::EyeCamera cam = perturbed_camera();
  int used = 0;
  const calib::CameraCalibration c = calibrate_rendered(cam, sim::PlanarTarget{}, 20, 11, &used);
  EXPECT_GE(used, 12);
  const optics::Camera& truth = cam.intrinsics;
  EXPECT_LT(std::abs(c.camera.fx / truth.fx - 1.0), 0.002);
  EXPECT_LT(std::abs(c.camera.fy / truth.fy - 1.0), 0.002);
  EXPECT_LT(std::abs(c.camera.cx - truth.cx), 0.5);
  EXPECT_LT(std::abs(c.camera.cy - truth.cy), 0.5);
  EXPECT_LT(c.rms_px, 0.2);
  expect_honest_uncertainty(c, truth);
}

TEST(CameraCalibration, RenderedCheckerboardIsLessPrecise) {
  // OpenCV's corners are about 3× noisier than circle centres (0.065 against 0.022 px RMS on these
  // renders), so over 30 views the principal point's 1σ is 0.3–0.45 px: the goal of 0.5 px is not
  // met reliably (docs/calibration.md). Asserted: the focal length and RMS goals, and an honest σ.
  const sim::EyeCamera cam = perturbed_camera();
  int used = 0;
  const calib::CameraCalibration c = calibrate_rendered(cam, checkerboard(), 30, 12, &used);
  EXPECT_GE(used, 20);
  EXPECT_LT(std::abs(c.camera.fx / cam.intrinsics.fx - 1.0), 0.002);
  EXPECT_LT(std::abs(c.camera.fy / cam.intrinsics.fy - 1.0), 0.002);
  EXPECT_LT(c.rms_px, 0.2);
  expect_honest_uncertainty(c, cam.intrinsics);
}

TEST(CameraCalibration, TooFewOrFlatViewsAreReported) {
  const sim::EyeCamera cam = perturbed_camera();
  const sim::PlanarTarget target;
  std::vector<std::vector<Vec2>> views = exact_views(cam.intrinsics, target, 2, 3);
  EXPECT_NE(test::error_of([&] { calib::calibrate_camera(views, target, 640, 480); }).find("at least 3"),
            std::string::npos);
  // Three views all parallel to the image plane leave the focal length undetermined.
  views.clear();
  sim::EyeCamera pinhole = cam;
  pinhole.intrinsics.distortion = {};
  for (int k = 0; k < 3; ++k) {
    optics::Pose pose = optics::Pose::Identity();
    pose.linear() = Eigen::AngleAxisd(0.2 * k, optics::Vec3::UnitZ()).toRotationMatrix();
    pose.translation() = optics::Vec3(-15.0 + k, -10.0, 70.0 + 5 * k);
    views.push_back(calib::reproject(pinhole.intrinsics, pose, target));
  }
  EXPECT_NE(test::error_of([&] { calib::calibrate_camera(views, target, 640, 480); }).find("tilt the target"),
            std::string::npos);
}

TEST(CaptureSet, ManifestRoundTripAndBadFields) {
  const std::string dir = test::private_temp_dir() + "capture_camera";
  sim::Scene scene;
  scene.camera = perturbed_camera();
  const sim::CaptureManifest written = sim::write_camera_captures(scene, sim::PlanarTarget{}, 3, 2, dir);
  const sim::CaptureManifest read = sim::read_capture_manifest(dir);
  EXPECT_EQ(read.images, written.images);
  EXPECT_EQ(read.target.columns, 11);
  EXPECT_DOUBLE_EQ(read.truth["camera"]["intrinsics"]["cx"].get<double>(), 327.3);
  // A wrong grid names the file and the field.
  test::write_temp("capture_camera/capture.json",
                   R"({"format": "hmdsim.capture/1", "step": "camera", "images": ["view_00.png"],
                       "target": {"pattern": "checkerboard", "grid": [8, 6], "pitch_mm": 3}})");
  test::expect_contains_all(test::error_of([&] { sim::read_capture_manifest(dir); }),
                            {"capture.json:", "/target/grid", "one odd and one even"});
  EXPECT_NE(test::error_of([&] { sim::read_capture_manifest(dir + "/nothing"); }).find("no capture manifest"),
            std::string::npos);
}

}  // namespace
}  // namespace hmd

namespace hmd {
namespace {

/// The bundled lens, moved and tilted away from the default headset's pose.
sim::Lens perturbed_lens() {
  sim::Lens lens;
  lens.optics = sim::load_system_file(test::source_path("scenes/lenses/dk1.json"));
  lens.hmd_from_lens = optics::pose_from_yaw_pitch_roll(optics::Vec3(33.2, -0.7, 53.1),
                                                        std::numbers::pi + 2.0 * std::numbers::pi / 180.0,
                                                        -1.5 * std::numbers::pi / 180.0, 0.0);
  return lens;
}

TEST(LensProfile, ExactPointsGiveTheExactSurfaces) {
  sim::LensScanOptions scan;
  scan.noise_um = 0.0;
  scan.holes = 0;
  const sim::Lens lens = perturbed_lens();
  const calib::LensProfileFit fit = calib::fit_lens_profile(sim::scan_lens(lens, scan));
  // The model (conic + A4 + A6) holds both true surfaces, so only the solver's tolerance is left.
  const std::array<double, 2> rms = calib::surface_rms_error_um(fit, lens);
  EXPECT_LT(rms[0], 0.01);
  EXPECT_LT(rms[1], 0.01);
  EXPECT_NEAR(fit.system.surfaces[0].thickness, 10.0, 1e-5);
  EXPECT_LT((fit.hmd_from_lens.translation() - lens.hmd_from_lens.translation()).norm(), 1e-5);
  EXPECT_GT(fit.hmd_from_lens.linear().col(2).dot(lens.hmd_from_lens.linear().col(2)), std::cos(1e-7));
  // The paper's quadratic profile of the eye side: z = p0 + p1 r + p2 r² through a paraboloid of
  // R = 28 mm with A4 = −2e-6: p2 is near 1/(2R), less the quartic's pull (fitted over r ≤ 18 mm).
  EXPECT_NEAR(fit.eye_side.polynomial[2], 1.0 / 56.0, 0.004);
}

TEST(LensProfile, NoisyScanWithHolesMeetsTheGoal) {
  // 5 µm noise, four 4 mm holes, ~18 000 points: the goal is surface RMS ≤ 5 µm over the clear
  // aperture. Averaging ~9 000 points of 5 µm noise into ~10 parameters leaves about
  // 5 µm · √(10 / 9000) ≈ 0.17 µm, so 1 µm (6×) is asserted as well.
  const sim::Lens lens = perturbed_lens();
  std::vector<optics::Vec3> cloud = sim::scan_lens(lens, sim::LensScanOptions{});
  // 40 stray points 0.3–1 mm off the lens (reconstruction errors) must be left out.
  core::Rng rng(9, 0);
  for (int i = 0; i < 40; ++i)
    cloud.push_back(cloud[i * 97] + (0.3 + 0.7 * rng.uniform()) * lens.hmd_from_lens.linear().col(2));
  const calib::LensProfileFit fit = calib::fit_lens_profile(cloud);
  EXPECT_GE(fit.outliers, 40);
  EXPECT_LT(fit.outliers, 60);  // and hardly any good point (4σ of the noise: 6e-5 of them)
  const std::array<double, 2> rms = calib::surface_rms_error_um(fit, lens);
  EXPECT_LT(rms[0], 1.0);
  EXPECT_LT(rms[1], 1.0);
  EXPECT_NEAR(fit.eye_side.rms_um, 5.0, 0.2);  // the residual is the scan's noise along the normal
  EXPECT_LT((fit.hmd_from_lens.translation() - lens.hmd_from_lens.translation()).norm(), 0.005);
  // The written system file loads and describes the same lens.
  const std::string path = test::write_temp("fitted_lens.json", calib::lens_system_json(fit, "fitted"));
  const optics::System loaded = sim::load_system_file(path);
  ASSERT_EQ(loaded.surfaces.size(), 2u);
  EXPECT_NEAR(loaded.surfaces[0].thickness, fit.system.surfaces[0].thickness, 1e-9);
  EXPECT_NEAR(optics::sag(loaded.surfaces[0].surface.shape, 225.0),
              optics::sag(fit.system.surfaces[0].surface.shape, 225.0), 1e-9);
}

TEST(LensProfile, CloudsThatAreNotALensAreReported) {
  core::Rng rng(3, 0);
  std::vector<optics::Vec3> ball;
  for (int i = 0; i < 500; ++i) ball.emplace_back(rng.normal(), rng.normal(), rng.normal());
  EXPECT_NE(test::error_of([&] { calib::fit_lens_profile(ball); }).find("not disc-like"), std::string::npos);
  EXPECT_NE(test::error_of([&] {
              calib::fit_lens_profile({ball.begin(), ball.begin() + 50});
            }).find("at least 200"),
            std::string::npos);
  // One face only: no two surfaces along the axis.
  sim::Lens lens = perturbed_lens();
  std::vector<optics::Vec3> one_face;
  const std::vector<optics::Vec3> both = sim::scan_lens(lens, sim::LensScanOptions{});
  for (size_t i = 0; i < both.size(); ++i) {
    const optics::Vec3 p = lens.hmd_from_lens.inverse() * both[i];
    if (std::abs(p.z() - optics::sag(lens.optics.surfaces[0].surface.shape, p.x() * p.x() + p.y() * p.y())) <
        0.1)
      one_face.push_back(both[i]);  // on the eye-side surface
  }
  EXPECT_NE(test::error_of([&] { calib::fit_lens_profile(one_face); }).find("two surfaces"),
            std::string::npos);
}

TEST(PointCloud, PlyAndXyzRoundTripAndBadFilesAreNamed) {
  const std::vector<optics::Vec3> points = {{1.5, -2.25, 3.0}, {0.0, 1e-9, -7.125}};
  for (const char* name : {"cloud.ply", "cloud.xyz"}) {
    const std::string path = test::private_temp_dir() + name;
    sim::write_point_cloud(path, points);
    const std::vector<optics::Vec3> back = sim::read_point_cloud(path);
    ASSERT_EQ(back.size(), 2u);
    EXPECT_LT((back[1] - points[1]).norm(), 1e-12);
  }
  // Binary little-endian PLY with an extra property, as scanners write it.
  std::string binary =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nend_header\n";
  const float xyz[3] = {1.0f, 2.0f, 3.5f};
  binary.append(reinterpret_cast<const char*>(xyz), sizeof xyz);
  binary.push_back('\x7f');
  EXPECT_EQ(sim::read_point_cloud(test::write_temp("bin.ply", binary))[0], optics::Vec3(1.0, 2.0, 3.5));
  test::expect_contains_all(test::error_of([] {
                              sim::read_point_cloud(test::write_temp(
                                  "short.ply",
                                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty "
                                  "double y\nproperty double z\nend_header\n1 2 3\n"));
                            }),
                            {"short.ply", "truncated: the header declares 3 vertices", "6 bytes"});
  // Counts are checked against the file's size before anything is allocated (issue 20): a 10^12-vertex
  // header over a few bytes, and a body with lines or bytes beyond the declared count.
  const std::string ascii_header =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nproperty double y\nproperty double z\n"
      "end_header\n";
  const std::string huge = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\n"
                           "property float y\nproperty float z\nend_header\n0123456789ab";
  test::expect_contains_all(test::error_of([&] { sim::read_point_cloud(test::write_temp("huge.ply", huge)); }),
                            {"huge.ply", "1000000000000 vertices", "more than the 12 bytes"});
  test::expect_contains_all(
      test::error_of([&] { sim::read_point_cloud(test::write_temp("extra.ply", ascii_header + "1 2 3\n4 5 6\n")); }),
      {"extra.ply", "more vertex lines than the header's 1"});
  test::expect_contains_all(
      test::error_of([&] { sim::read_point_cloud(test::write_temp("wide.ply", ascii_header + "1 2 3 4\n")); }),
      {"wide.ply", "vertex 0: more values than the header's 3 properties"});
  std::string binary_over_text = ascii_header + "0.5 0.25 1.0\n";
  binary_over_text.replace(binary_over_text.find("ascii"), 5, "binary_little_endian");
  binary_over_text.replace(binary_over_text.find("double x"), 8, "float x");
  binary_over_text.replace(binary_over_text.find("double y"), 8, "float y");
  binary_over_text.replace(binary_over_text.find("double z"), 8, "float z");
  test::expect_contains_all(
      test::error_of([&] { sim::read_point_cloud(test::write_temp("text.ply", binary_over_text)); }),
      {"text.ply", "binary_little_endian but the body is text"});
  test::expect_contains_all(test::error_of([&] { sim::read_point_cloud(test::write_temp("long.ply", binary + "xy")); }),
                            {"long.ply", "of 13 bytes, but 15 bytes follow the header"});
  // Faces after the vertices are allowed (and skipped).
  EXPECT_EQ(sim::read_point_cloud(test::write_temp("faces.ply", ascii_header.substr(0, ascii_header.size() - 11) +
                                                                    "element face 1\nproperty list uchar int vertex_indices\n"
                                                                    "end_header\n1 2 3\n3 0 0 0\n"))
                .size(),
            1u);
  test::expect_contains_all(
      test::error_of([] {
        sim::read_point_cloud(test::write_temp("noz.ply",
                                               "ply\nformat ascii 1.0\nelement vertex 1\nproperty double "
                                               "x\nproperty double y\nend_header\n1 2\n"));
      }),
      {"noz.ply", "no x, y and z"});
  test::expect_contains_all(
      test::error_of([] { sim::read_point_cloud(test::write_temp("bad.xyz", "1 2 3\n4 five 6\n")); }),
      {"bad.xyz:2", "expected three numbers"});
  std::string with_nan = binary;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  with_nan.replace(with_nan.size() - 13, 4, reinterpret_cast<const char*>(&nan), 4);
  test::expect_contains_all(
      test::error_of([&] { sim::read_point_cloud(test::write_temp("nan.ply", with_nan)); }),
      {"nan.ply", "point 0 has a non-finite coordinate"});
  test::expect_contains_all(
      test::error_of([] { sim::read_point_cloud(test::write_temp("empty.xyz", "# nothing\n")); }),
      {"empty.xyz", "no points"});
  test::expect_contains_all(
      test::error_of([] { sim::read_point_cloud(test::private_temp_dir() + "missing.ply"); }),
      {"missing.ply", "cannot open"});
}

}  // namespace
}  // namespace hmd

namespace hmd {
namespace {

/// The bundled headset with the camera and mirror moved off their CAD poses, and a distorted camera.
sim::Scene perturbed_headset() {
  sim::Scene scene = sim::load_scene_file(
      test::source_path("scenes/stengel2015.json"),
      {"headset.camera.position_mm=[70.6,0.3,45.7]", "headset.camera.look_at_mm=[40.3,-0.2,20.1]",
       "headset.hot_mirror.tilt_deg=19.8", "headset.hot_mirror.center_mm=[40.2,0.1,19.7]"});
  scene.camera.intrinsics = perturbed_camera().intrinsics;
  return scene;
}

std::vector<std::vector<Vec2>> detect_all(const sim::CaptureManifest& m) {
  std::vector<std::vector<Vec2>> out;
  for (const std::string& path : m.images) {
    cv::Mat grey;
    tracking::load_eye_image(path).convertTo(grey, CV_8U, 255.0);
    if (auto f = calib::detect_target(grey, m.target)) out.push_back(*f);
  }
  return out;
}

TEST(HeadsetPose, CameraAndMirrorFromTheirPatterns) {
  const sim::Scene scene = perturbed_headset();
  const std::string dir = test::private_temp_dir();
  sim::PlanarTarget auto_target;  // pitch and radius fitted to the view
  auto_target.pitch = 0.0;
  auto_target.circle_radius = 0.0;
  const sim::CaptureManifest display =
      sim::write_placed_target_captures(scene, auto_target, "camera-pose", 3, 5, dir + "pose");
  const std::vector<std::vector<Vec2>> display_frames = detect_all(display);
  ASSERT_EQ(display_frames.size(), 3u);
  // With the true intrinsics. The covariance describes image noise only: the dot detector's own bias
  // (about 0.01 px) is not in it, and here leaves 8 µm against a 1σ of 2 µm (docs/calibration.md).
  // Asserted: 10 µm and 0.01°, a tenth of the mirror's goals that this pose feeds.
  const calib::CameraPose pose = calib::camera_pose_from_display(scene.camera.intrinsics, display_frames,
                                                                 display.target, display.target_placement);
  const optics::Pose& truth = scene.camera.hmd_from_camera;
  const optics::Vec3 position_error = pose.hmd_from_camera.translation() - truth.translation();
  EXPECT_LT(position_error.norm(), 0.01);
  const double rotation_error =
      Eigen::AngleAxisd(pose.hmd_from_camera.linear().transpose() * truth.linear()).angle() * 180 /
      std::numbers::pi;
  EXPECT_LT(rotation_error, 0.01);

  const sim::CaptureManifest mirror =
      sim::write_placed_target_captures(scene, auto_target, "mirror", 3, 6, dir + "mirror");
  const calib::MirrorPose m =
      calib::mirror_pose_from_target(scene.camera.intrinsics, pose.hmd_from_camera, pose.covariance,
                                     detect_all(mirror), mirror.target, mirror.target_placement);
  // The goals: tilt within 0.05°, position within 0.1 mm; and the errors within 4σ.
  EXPECT_NEAR(m.tilt_deg, 19.8, 0.05);
  EXPECT_NEAR(m.tilt_deg, 19.8, 4 * m.tilt_sd_deg + 1e-4);
  EXPECT_NEAR(m.roll_deg, 0.0, 4 * m.roll_sd_deg + 1e-4);
  const optics::Vec3 centre_error =
      m.hmd_from_mirror.translation() - scene.mirror.hmd_from_mirror.translation();
  EXPECT_LT(centre_error.norm(), 0.1);
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(centre_error(i)), 4 * m.center_sd_mm(i) + 1e-4) << i;
}

TEST(HeadsetPose, TheIntrinsicsErrorIsInTheCovariance) {
  // With step 1's intrinsics instead of the true ones, their error dominates the camera pose's, and
  // the covariance carried from step 1 must cover it: each error within 4σ.
  const sim::Scene scene = perturbed_headset();
  int used = 0;
  const calib::CameraCalibration cal = calibrate_rendered(scene.camera, sim::PlanarTarget{}, 20, 11, &used);
  sim::PlanarTarget auto_target;
  auto_target.pitch = 0.0;
  auto_target.circle_radius = 0.0;
  const sim::CaptureManifest display = sim::write_placed_target_captures(
      scene, auto_target, "camera-pose", 1, 5, test::private_temp_dir() + "pose_cal");
  const calib::CameraPose noise_only = calib::camera_pose_from_display(
      cal.camera, detect_all(display), display.target, display.target_placement);
  const calib::CameraPose pose = calib::camera_pose_from_display(
      cal.camera, detect_all(display), display.target, display.target_placement, cal.covariance);
  EXPECT_GT(pose.position_sd_mm.norm(), 2.0 * noise_only.position_sd_mm.norm());
  const optics::Vec3 error = pose.hmd_from_camera.translation() - scene.camera.hmd_from_camera.translation();
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(error(i)), 4 * pose.position_sd_mm(i)) << i;
}

TEST(HeadsetPose, APatternTooBigForTheViewIsReported) {
  sim::PlanarTarget big;
  big.pitch = 9.0;
  big.circle_radius = 2.0;
  test::expect_contains_all(test::error_of([&] {
                              sim::write_placed_target_captures(perturbed_headset(), big, "mirror", 1, 1,
                                                                test::private_temp_dir() + "big");
                            }),
                            {"11x8 circle grid at 9 mm pitch does not fit in the camera's view"});
}

}  // namespace
}  // namespace hmd

namespace hmd {
namespace {

TEST(LensIor, RenderedRingsGiveTheIorAtBothWavelengths) {
  // The paper's fitted values as the truth (constant media), through the bundled lens geometry.
  const optics::System lens = sim::load_system_file(test::source_path("scenes/lenses/dk1.json"));
  const sim::EyeCamera cam = perturbed_camera();
  for (const auto& [wavelength, truth] : {std::pair{560.0, 1.515}, std::pair{950.0, 1.472}}) {
    std::vector<calib::IorView> views;
    for (const double distance : {20.0, 35.0, 50.0}) {
      calib::IorView v;
      v.bench.camera = cam.intrinsics;
      v.bench.pattern_distance = distance;
      const cv::Mat grey = grey8(sim::capture_ior_view(
          v.bench, lens, sim::bench_lens(lens, wavelength, truth), cam.sensor, wavelength, 3));
      v.measured_px = calib::measure_ring_radii(grey, cam.intrinsics);
      // Every edge inside the rim is measured where the ray trace puts it: 0.05 px is 5× the RMS seen.
      const optics::Chain chain = sim::bench_lens(lens, wavelength, truth);
      for (size_t e = 0; e + 1 < v.measured_px.size(); ++e) {
        const std::optional<double> model =
            calib::model_ring_radius(v.bench, lens, chain, static_cast<int>(e));
        ASSERT_TRUE(model);
        EXPECT_NEAR(v.measured_px[e], *model, 0.05) << wavelength << " nm, " << distance << " mm, edge " << e;
      }
      views.push_back(v);
    }
    const calib::IorFit fit = calib::fit_lens_ior(views, lens, wavelength);
    // The goal is ±0.002; measured errors are near 1e-5, so a tenth of the goal is asserted.
    EXPECT_NEAR(fit.ior, truth, 2e-4) << wavelength;
    EXPECT_NEAR(fit.ior, truth, 4 * fit.stddev + 1e-5) << wavelength;
    EXPECT_GE(fit.edges, 6);
  }
}

/// Step 5's headset: perturbed_headset with the lens moved and tilted off its CAD placement.
sim::Scene holder_headset() {
  sim::Scene scene = perturbed_headset();
  calib::LensPlacement lens;
  lens.vertex = optics::Vec3(33.2, -0.7, 53.1);
  lens.yaw = 2.0 * std::numbers::pi / 180.0;
  lens.pitch = -1.5 * std::numbers::pi / 180.0;
  scene.lens.hmd_from_lens = lens.hmd_from_lens();
  return scene;
}

calib::HolderView holder_view(const sim::Scene& scene) {
  calib::HolderView v;
  v.camera = scene.camera.intrinsics;
  v.hmd_from_camera = scene.camera.hmd_from_camera;
  v.hmd_from_mirror = scene.mirror.hmd_from_mirror;
  v.face_z = scene.holder.display_face_z;
  v.inner_radius = scene.holder.ring_inner_radius;
  v.outer_radius = scene.holder.ring_outer_radius;
  return v;
}

constexpr double kRad = std::numbers::pi / 180.0;

TEST(LensHolder, AutomaticDerivativesMatchFiniteDifferences) {
  const sim::Scene scene = holder_headset();
  const calib::HolderView view = holder_view(scene);
  const calib::ViewConstants k(view);
  const std::optional<calib::MirroredRay> ray = calib::mirrored_ray(view, Vec2(520.0, 250.0));
  ASSERT_TRUE(ray);
  calib::RingEdgeResidual residual{&k, *ray, Vec2(520.0, 250.0), Vec2(0.8, 0.6), 19.5, 12.0};
  ceres::AutoDiffCostFunction<calib::RingEdgeResidual, 1, 3, 2> cost(new calib::RingEdgeResidual(residual));
  double vertex[3] = {32.5, -0.4, 52.6}, angles[2] = {0.03, -0.02};
  double* params[2] = {vertex, angles};
  double r = 0.0, j0[3], j1[2];
  double* jacobians[2] = {j0, j1};
  ASSERT_TRUE(cost.Evaluate(params, &r, jacobians));
  // Central differences with h = 1e-6 mm or rad: truncation O(h²) and rounding O(ε/h) stay far below
  // the tolerance, 1e-5 of the derivative's scale (px per mm or per rad).
  for (int block = 0; block < 2; ++block)
    for (int i = 0; i < (block == 0 ? 3 : 2); ++i) {
      double* x = params[block];
      const double keep = x[i], h = 1e-6;
      double rp = 0.0, rm = 0.0;
      x[i] = keep + h;
      ASSERT_TRUE(residual(vertex, angles, &rp));
      x[i] = keep - h;
      ASSERT_TRUE(residual(vertex, angles, &rm));
      x[i] = keep;
      const double fd = (rp - rm) / (2 * h), ad = block == 0 ? j0[i] : j1[i];
      EXPECT_NEAR(ad, fd, 1e-5 * std::max(1.0, std::abs(fd))) << "block " << block << " param " << i;
    }
}

TEST(LensHolder, ExactEdgesGiveTheExactPlacementFromMillimetresAway) {
  const sim::Scene scene = holder_headset();
  const calib::HolderView view = holder_view(scene);
  const calib::LensPlacement truth = calib::LensPlacement::from_pose(scene.lens.hmd_from_lens);
  // Both circles' exact images over the sensor, each point's gradient along the image of the radius
  // (outwards on the inner circle, inwards on the outer: the ring is between them).
  std::vector<calib::EdgePoint> edges;
  for (const bool inner : {true, false}) {
    const double radius = inner ? view.inner_radius : view.outer_radius;
    const std::vector<Vec2> on = calib::project_ring(view, truth, radius, 720);
    const std::vector<Vec2> out = calib::project_ring(view, truth, radius + 0.01, 720);
    ASSERT_EQ(on.size(), out.size());
    for (size_t i = 0; i < on.size(); ++i)
      if (view.camera.contains(on[i]))
        edges.push_back({on[i], (inner ? 1.0 : -1.0) * (out[i] - on[i]).normalized()});
  }
  ASSERT_GT(edges.size(), 200u);
  calib::LensPlacement start = calib::LensPlacement::from_pose(
      sim::load_scene_file(test::source_path("scenes/stengel2015.json")).lens.hmd_from_lens);
  start.vertex += optics::Vec3(2.4, -1.7, 1.2);  // the coarse search's grid does not contain the truth
  const calib::LensHolderFit fit = calib::fit_lens_holder(edges, view, start);
  EXPECT_LT((fit.lens.vertex - truth.vertex).norm(), 1e-6);
  EXPECT_LT(std::acos(std::min(1.0, fit.lens.axis().dot(truth.axis()))), 1e-6 * kRad);
  EXPECT_LT(fit.rms_px, 1e-6);
  EXPECT_EQ(fit.rejected_points, 0);
  // The synthesised ellipses are the measured ones.
  for (const calib::RingEllipses& e : fit.ellipses) {
    ASSERT_TRUE(e.measured.ellipse && e.synthesised.ellipse);
    EXPECT_LT((e.measured.ellipse->center - e.synthesised.ellipse->center).norm(), 1e-4);
  }
}

TEST(LensHolder, RenderedRingMeetsTheGoals) {
  const sim::Scene scene = holder_headset();
  const calib::HolderView view = holder_view(scene);
  const sim::CaptureManifest m =
      sim::write_lens_holder_captures(scene, 1, 16, 3, test::private_temp_dir() + "holder_set");
  cv::Mat grey;
  tracking::load_eye_image(m.images[0]).convertTo(grey, CV_8U, 255.0);
  const std::vector<calib::EdgePoint> edges = calib::ring_edge_points(grey);
  const calib::LensPlacement start = calib::LensPlacement::from_pose(
      sim::load_scene_file(test::source_path("scenes/stengel2015.json")).lens.hmd_from_lens);
  const calib::LensHolderFit fit = calib::fit_lens_holder(edges, view, start);
  const calib::LensPlacement truth = calib::LensPlacement::from_pose(scene.lens.hmd_from_lens);
  // The goals: the holder (ring centre) within 0.1 mm, its tilt within 0.2°; the edges within 0.3 px
  // RMS (the sensor noise and the render's anti-aliasing). The true camera and mirror are used, so
  // the errors must also lie within 4σ of the solver's own uncertainty.
  const optics::Vec3 error = fit.lens.ring_center(view.face_z) - truth.ring_center(view.face_z);
  EXPECT_LT(error.norm(), 0.1);
  EXPECT_LT(std::acos(std::min(1.0, fit.lens.axis().dot(truth.axis()))) / kRad, 0.2);
  EXPECT_LT(fit.rms_px, 0.3);
  EXPECT_GT(fit.inner_points, 100);
  EXPECT_GT(fit.outer_points, 100);
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(error[i]), 4.0 * fit.ring_center_sd_mm[i]) << "axis " << i;
  EXPECT_LT(std::abs(fit.lens.yaw - truth.yaw) / kRad, 4.0 * fit.yaw_sd_deg);
  EXPECT_LT(std::abs(fit.lens.pitch - truth.pitch) / kRad, 4.0 * fit.pitch_sd_deg);
}

TEST(LensHolder, NoRingIsReported) {
  EXPECT_TRUE(calib::ring_edge_points(cv::Mat::zeros(480, 640, CV_8UC1)).empty());
  const sim::Scene scene = holder_headset();
  EXPECT_NE(test::error_of([&] {
              calib::fit_lens_holder({}, holder_view(scene),
                                     calib::LensPlacement::from_pose(scene.lens.hmd_from_lens));
            }).find("the reflective ring's edges were not found"),
            std::string::npos);
  sim::Scene dark = scene;
  dark.ring_lights.positions_in_hmd.clear();
  EXPECT_NE(test::error_of([&] {
              sim::write_lens_holder_captures(dark, 1, 1, 1, test::private_temp_dir() + "no_holder_set");
            }).find("no LEDs to light the reflective ring"),
            std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(test::private_temp_dir() + "no_holder_set"));
}

TEST(LensIor, NoRingsIsReported) {
  const optics::System lens = sim::load_system_file(test::source_path("scenes/lenses/dk1.json"));
  calib::IorView v;
  v.bench.camera = perturbed_camera().intrinsics;
  v.measured_px = calib::measure_ring_radii(cv::Mat::zeros(480, 640, CV_8UC1), v.bench.camera);
  EXPECT_TRUE(v.measured_px.empty());
  EXPECT_NE(test::error_of([&] { calib::fit_lens_ior({v}, lens, 830.0); }).find("no ring edge"),
            std::string::npos);
}

}  // namespace
}  // namespace hmd

namespace hmd {
namespace {

TEST(CalibratedHeadset, TheStepsResultsLoadBackFromTheSceneFile) {
  const std::string nominal = test::source_path("scenes/stengel2015.json");
  const sim::Scene truth = perturbed_headset();
  sim::HeadsetCalibration c;
  c.camera = truth.camera.intrinsics;
  c.hmd_from_camera = truth.camera.hmd_from_camera;
  c.hmd_from_mirror = truth.mirror.hmd_from_mirror;
  c.lens_system_file = test::source_path("scenes/lenses/dk1.json");
  c.hmd_from_lens = perturbed_lens().hmd_from_lens;
  c.lens_ior = {{560.0, 1.515}, {950.0, 1.472}};
  const std::string out = test::private_temp_dir() + "calibrated/headset.json";
  std::filesystem::create_directories(std::filesystem::path(out).parent_path());
  sim::write_calibrated_scene(nominal, c, out);
  const sim::Scene back = sim::load_scene_file(out);
  EXPECT_NEAR(back.camera.intrinsics.cx, truth.camera.intrinsics.cx, 1e-9);
  EXPECT_NEAR(back.camera.intrinsics.distortion.p2, truth.camera.intrinsics.distortion.p2, 1e-12);
  EXPECT_LT((back.camera.hmd_from_camera.matrix() - truth.camera.hmd_from_camera.matrix()).norm(), 1e-9);
  EXPECT_LT((back.mirror.hmd_from_mirror.matrix() - truth.mirror.hmd_from_mirror.matrix()).norm(), 1e-9);
  // The lens's pose through the scene's yaw/pitch form (its roll about the axis is immaterial).
  EXPECT_LT((back.lens.hmd_from_lens.translation() - c.hmd_from_lens->translation()).norm(), 1e-9);
  EXPECT_LT(back.lens.hmd_from_lens.linear().col(2).cross(c.hmd_from_lens->linear().col(2)).norm(), 1e-9);
  // The Cauchy medium passes through both measured IORs.
  EXPECT_NEAR(back.lens.optics.surfaces[0].medium_after.index(560.0), 1.515, 1e-12);
  EXPECT_NEAR(back.lens.optics.surfaces[0].medium_after.index(950.0), 1.472, 1e-12);
  // The eye's files still resolve from the new place.
  EXPECT_EQ(back.eye.optics.surfaces.size(), truth.eye.optics.surfaces.size());
}

}  // namespace
}  // namespace hmd
