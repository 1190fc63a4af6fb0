// The pipeline's pieces: the built headset (deviations drawn from tolerances and a seed), the
// true-versus-recovered comparison, and the self-contained HTML page.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "hmd/sim/built_headset.hpp"
#include "hmd/core/html_page.hpp"
#include "hmd/sim/scene_file.hpp"
#include "test_support.hpp"

namespace hmd {
namespace {

using test::error_of;
using test::private_temp_dir;
using test::source_path;
namespace fs = std::filesystem;

const std::string kRight = source_path("scenes/stengel2015.json");
const std::string kLeft = source_path("scenes/stengel2015-left.json");

/// The built headset written beside the nominal's folder structure and loaded back as a scene.
sim::Scene load_built(const sim::BuiltHeadset& b, const std::string& name) {
  const std::string path = private_temp_dir() + name;
  sim::write_scene_file(b.scene, kRight, path);
  return sim::load_scene_file(path);
}

TEST(BuiltHeadset, TheSameSeedBuildsTheSameHeadsetAndEachEyeItsOwn) {
  const sim::HeadsetTolerances t;
  EXPECT_EQ(sim::HeadsetBuilder(kRight, t).build(7).scene, sim::HeadsetBuilder(kRight, t).build(7).scene);
  EXPECT_NE(sim::HeadsetBuilder(kRight, t).build(7).deviations,
            sim::HeadsetBuilder(kRight, t).build(8).deviations);
  // The left eye of seed 7 is not the right eye's deviations mirrored or repeated.
  EXPECT_NE(sim::HeadsetBuilder(kRight, t).build(7).deviations["lens_ior_offset"],
            sim::HeadsetBuilder(kLeft, t).build(7).deviations["lens_ior_offset"]);
}

TEST(BuiltHeadset, ZeroTolerancesLeaveTheNominalHeadset) {
  sim::HeadsetTolerances zero;
  for (double* v :
       {&zero.lens_decenter_mm, &zero.lens_axial_mm, &zero.lens_tilt_deg, &zero.lens_ior,
        &zero.mirror_position_mm, &zero.mirror_tilt_deg, &zero.camera_position_mm, &zero.camera_pointing_deg,
        &zero.camera_fov_deg, &zero.eye_lateral_mm, &zero.eye_vertical_mm, &zero.eye_relief_mm})
    *v = 0.0;
  const sim::Scene nominal = sim::load_scene_file(kRight);
  const sim::Scene built = load_built(sim::HeadsetBuilder(kRight, zero).build(3), "zero.json");
  for (const sim::ComparedValue& v : sim::compare_headsets(nominal, built, built, {830.0, 560.0}))
    EXPECT_NEAR(v.nominal_error(), 0.0, 1e-12) << v.name;
}

// Every deviation is the drawn value, applied exactly: the comparison sees −deviation as the
// nominal's error.
TEST(BuiltHeadset, TheDrawnDeviationsAreTheBuiltHeadsetsOwn) {
  const sim::BuiltHeadset b = sim::HeadsetBuilder(kRight, {}).build(11);
  const sim::Scene nominal = sim::load_scene_file(kRight), built = load_built(b, "built.json");
  const std::vector<sim::ComparedValue> c = sim::compare_headsets(nominal, built, built, {830.0, 560.0});
  const auto value = [&](const std::string& name) {
    for (const sim::ComparedValue& v : c)
      if (v.name == name) return v;
    ADD_FAILURE() << "no " << name;
    return sim::ComparedValue{};
  };
  const nlohmann::json& d = b.deviations;
  EXPECT_NEAR(-value("lens vertex x").nominal_error(), d["lens_vertex_mm"][0].get<double>(), 1e-12);
  EXPECT_NEAR(-value("lens vertex z").nominal_error(), d["lens_vertex_mm"][2].get<double>(), 1e-12);
  EXPECT_NEAR(-value("lens yaw").nominal_error(), d["lens_yaw_deg"].get<double>(), 1e-9);
  EXPECT_NEAR(-value("lens pitch").nominal_error(), d["lens_pitch_deg"].get<double>(), 1e-9);
  EXPECT_NEAR(-value("mirror tilt").nominal_error(), d["mirror_tilt_deg"].get<double>(), 1e-9);
  EXPECT_NEAR(-value("mirror centre y").nominal_error(), d["mirror_center_mm"][1].get<double>(), 1e-12);
  EXPECT_NEAR(-value("camera centre z").nominal_error(), d["camera_position_mm"][2].get<double>(), 1e-12);
  EXPECT_NEAR(-value("eye centre z").nominal_error(), d["eye_center_mm"][2].get<double>(), 1e-12);
  // The glass batch's offset shifts the index by the same amount at every wavelength.
  const double dn = d["lens_ior_offset"].get<double>();
  EXPECT_NEAR(-value("lens IOR at 830 nm").nominal_error(), dn, 1e-14);
  EXPECT_NEAR(-value("lens IOR at 560 nm").nominal_error(), dn, 1e-14);
  // The overrides give the same headset as the document.
  const sim::Scene from_overrides = sim::load_scene_file(kRight, b.overrides);
  for (const sim::ComparedValue& v : sim::compare_headsets(nominal, built, from_overrides, {830.0, 560.0}))
    EXPECT_EQ(v.error(), 0.0) << v.name;
  // The camera's aim turns by the two drawn angles (composed: exact to second order, < 1e-4° here).
  const double ax = d["camera_pointing_deg"][0].get<double>(), ay = d["camera_pointing_deg"][1].get<double>();
  const sim::Vec3 v0 = nominal.camera.hmd_from_camera.linear().col(2),
                  v1 = built.camera.hmd_from_camera.linear().col(2);
  EXPECT_NEAR(std::acos(std::clamp(v0.dot(v1), -1.0, 1.0)) * 180.0 / std::numbers::pi, std::hypot(ax, ay),
              1e-4);
  // … about the nominal camera's own x and then y axes, in that order and sense.
  const Eigen::Matrix3d& axes = nominal.camera.hmd_from_camera.linear();
  const double k = std::numbers::pi / 180.0;
  const sim::Vec3 turned =
      (Eigen::AngleAxisd(ax * k, axes.col(0)) * Eigen::AngleAxisd(ay * k, axes.col(1))) * v0;
  EXPECT_LT((turned - v1).norm(), 1e-9);
}

// Over many headsets each deviation has the truncated normal's spread: for truncation at ±2.5σ the
// standard deviation is σ·sqrt(1 − 2·2.5·φ(2.5)/(2Φ(2.5) − 1)) = 0.95462σ. 1500 headsets estimate it
// to 1.8 % (1σ); the tolerance is 6 %. No draw exceeds the truncation.
TEST(BuiltHeadset, DeviationsFollowTheTruncatedNormal) {
  const sim::HeadsetTolerances t;
  double sum2_ior = 0.0, sum2_eye = 0.0, max_ior = 0.0;
  constexpr int kHeadsets = 1500;
  const sim::HeadsetBuilder builder(kRight, t);
  for (int s = 0; s < kHeadsets; ++s) {
    const nlohmann::json d = builder.build(static_cast<std::uint64_t>(s)).deviations;
    const double dn = d["lens_ior_offset"].get<double>(), dz = d["eye_center_mm"][2].get<double>();
    sum2_ior += dn * dn;
    sum2_eye += dz * dz;
    max_ior = std::max(max_ior, std::abs(dn));
  }
  const double expected = 0.95462;
  EXPECT_NEAR(std::sqrt(sum2_ior / kHeadsets) / t.lens_ior, expected, 0.06);
  EXPECT_NEAR(std::sqrt(sum2_eye / kHeadsets) / t.eye_relief_mm, expected, 0.06);
  EXPECT_LE(max_ior, t.truncation_sigma * t.lens_ior);
}

TEST(BuiltHeadset, ToleranceFilesAreCheckedLikeScenes) {
  const std::string dir = private_temp_dir();
  const auto file = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir + name) << text;
    return dir + name;
  };
  const sim::HeadsetTolerances t = sim::load_headset_tolerances(
      file("ok.json", R"({"format": "hmdsim.tolerances/1", "tolerances": {"lens_ior": 0.002}})"));
  EXPECT_EQ(t.lens_ior, 0.002);
  EXPECT_EQ(t.mirror_tilt_deg, sim::HeadsetTolerances{}.mirror_tilt_deg);
  EXPECT_NE(error_of([&] {
              sim::load_headset_tolerances(file(
                  "neg.json", "{\"format\": \"hmdsim.tolerances/1\",\n \"tolerances\": {\"lens_ior\": -1}}"));
            }).find("neg.json:2:"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              sim::load_headset_tolerances(dir + "neg.json");
            }).find("/tolerances/lens_ior: lens_ior is a 1-sigma tolerance: it must be >= 0"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              sim::load_headset_tolerances(
                  file("key.json", R"({"format": "hmdsim.tolerances/1", "tolerances": {"lens_iro": 0.1}})"));
            }).find("/tolerances/lens_iro"),
            std::string::npos);
  EXPECT_NE(
      error_of([&] {
        sim::load_headset_tolerances(file("fmt.json", R"({"format": "hmdsim.scene/1", "tolerances": {}})"));
      }).find("/format: unsupported format"),
      std::string::npos);
  EXPECT_NE(
      error_of([&] {
        sim::load_headset_tolerances(file(
            "cut.json", R"({"format": "hmdsim.tolerances/1", "tolerances": {"truncation_sigma": 0.1}})"));
      }).find("truncation_sigma must lie within [0.5, 6]"),
      std::string::npos);
}

// The scene writer validates before it writes: an impossible built headset leaves no file.
TEST(BuiltHeadset, AnInvalidSceneIsNeverWritten) {
  sim::BuiltHeadset b = sim::HeadsetBuilder(kRight, {}).build(1);
  b.scene["headset"]["lens"]["ior_offset"] = 0.2;
  const std::string path = private_temp_dir() + "invalid.json";
  EXPECT_NE(error_of([&] { sim::write_scene_file(b.scene, kRight, path); }).find("/headset/lens/ior_offset"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".check.json"));
}

// RFC 4648 §10's test vectors.
TEST(HtmlPage, Base64AndEscaping) {
  const std::vector<std::pair<std::string, std::string>> vectors = {{"", ""},
                                                                    {"f", "Zg=="},
                                                                    {"fo", "Zm8="},
                                                                    {"foo", "Zm9v"},
                                                                    {"foob", "Zm9vYg=="},
                                                                    {"fooba", "Zm9vYmE="},
                                                                    {"foobar", "Zm9vYmFy"}};
  for (const auto& [in, out] : vectors) EXPECT_EQ(core::base64(in), out) << in;
  EXPECT_EQ(core::base64(std::string("\xff\x00\x80", 3)), "/wCA");
  EXPECT_EQ(core::html_escape("a<b & \"c\" 'd'>"), "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;");
}

TEST(HtmlPage, InlinesPngsAndRefusesOtherFiles) {
  const std::string dir = private_temp_dir();
  const std::string png = dir + "one.png";
  const std::string bytes = std::string("\x89PNG\r\n\x1a\n", 8) + "rest";
  std::ofstream(png, std::ios::binary) << bytes;
  core::HtmlPage page("T <1>");
  page.images({{png, "a & b"}});
  const std::string html = page.html();
  EXPECT_NE(html.find("<title>T &lt;1&gt;</title>"), std::string::npos);
  EXPECT_NE(html.find("src=\"data:image/png;base64," + core::base64(bytes) + "\""), std::string::npos);
  EXPECT_NE(html.find("<figcaption>a &amp; b</figcaption>"), std::string::npos);
  std::ofstream(dir + "text.png") << "not a png";
  EXPECT_NE(error_of([&] {
              page.images({{dir + "text.png", ""}});
            }).find("text.png: not a PNG"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              page.images({{dir + "missing.png", ""}});
            }).find("missing.png: cannot read"),
            std::string::npos);
}

}  // namespace
}  // namespace hmd
