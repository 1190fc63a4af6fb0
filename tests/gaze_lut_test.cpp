// The gaze LUT file and its interpolation (calib/gaze_lut.hpp).
#include "hmd/calib/gaze_lut.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <numbers>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/random.hpp"
#include "hmd/sim/scene_file.hpp"
#include "test_support.hpp"

namespace hmd::calib {
namespace {

// The screen as an affine function of the pupil centre, and a view that rotates with it.
Eigen::Vector2d screen_of(const Eigen::Vector2d& p) {
  return Eigen::Vector2d(12.5 * p.x() - 3.0 * p.y() + 400.0, 2.0 * p.x() + 11.0 * p.y() - 150.0);
}
Eigen::Vector3d view_of(const Eigen::Vector2d& p) {
  return Eigen::Vector3d(0.004 * (p.x() - 320.0), 0.004 * (p.y() - 240.0), 1.0).normalized();
}

/// An n × n grid of samples over [200, 440] × [120, 360] px, jittered by up to ±5 px, each square
/// split into two triangles.
GazeLut grid_lut(int n) {
  GazeLut lut;
  lut.eye = LutEye::kRight;
  lut.headset_hash = 0x1234abcd5678ef01ull;
  lut.wavelength_nm = 850.0;
  lut.camera_px = {640, 480};
  lut.screen_px = {1280, 1600};
  lut.sampling = "test grid";
  core::Rng rng(7, 0);
  const double step = 240.0 / (n - 1);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const bool edge = x == 0 || y == 0 || x == n - 1 || y == n - 1;
      const Eigen::Vector2d jitter =
          edge ? Eigen::Vector2d::Zero()
               : Eigen::Vector2d(10.0 * (rng.uniform() - 0.5), 10.0 * (rng.uniform() - 0.5));
      const Eigen::Vector2d p = Eigen::Vector2d(200.0 + x * step, 120.0 + y * step) + jitter;
      lut.samples.push_back({p, screen_of(p), view_of(p)});
    }
  for (int y = 0; y + 1 < n; ++y)
    for (int x = 0; x + 1 < n; ++x) {
      const auto i = static_cast<std::uint32_t>(y * n + x);
      const auto row = static_cast<std::uint32_t>(n);
      lut.triangles.push_back({i, i + 1, i + row});
      lut.triangles.push_back({i + 1, i + row + 1, i + row});
    }
  return lut;
}

using test::error_of;

/// CRC-32 (IEEE) bit by bit, independent of the reader's table-driven one.
std::uint32_t crc32_bitwise(const std::string& bytes, std::size_t from) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = from; i < bytes.size(); ++i) {
    c ^= static_cast<std::uint8_t>(bytes[i]);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

/// The bytes with their CRC field (offset 12) recomputed, to forge valid-checksum damage.
std::string with_crc(std::string bytes) {
  const std::uint32_t sum = crc32_bitwise(bytes, 16);
  for (int i = 0; i < 4; ++i)
    bytes[12 + static_cast<std::size_t>(i)] = static_cast<char>((sum >> (8 * i)) & 0xFFu);
  return bytes;
}

TEST(GazeLut, BarycentricInterpolationReproducesAnAffineMapExactly) {
  const GazeLutIndex index(grid_lut(12));
  core::Rng rng(3, 1);
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector2d p(200.0 + 240.0 * rng.uniform(), 120.0 + 240.0 * rng.uniform());
    const GazeLutIndex::Result r = index.query(p);
    ASSERT_TRUE(r.inside) << p.transpose();
    // Exact up to rounding: the values are ~5000 px, so 1e-9 px is a few ulps.
    EXPECT_LT((r.screen_px - screen_of(p)).norm(), 1e-9) << p.transpose();
    EXPECT_NEAR(r.view.norm(), 1.0, 1e-12);
  }
}

TEST(GazeLut, TheBlendedViewIsWithin1e5DegreesOfSphericalInterpolationAt1Degree) {
  // Views 1° apart along an edge: the normalised blend against the angle t · 1° that spherical
  // interpolation gives (docs/lut-format.md; the largest difference is 4.9e-6°, at t ≈ 0.21 and 0.79).
  GazeLut lut = grid_lut(3);
  const double one = std::numbers::pi / 180.0;
  const Eigen::Vector3d v0 = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d v1 = Eigen::AngleAxisd(one, Eigen::Vector3d::UnitY()) * v0;
  for (GazeLutSample& s : lut.samples) s.view = v0;
  lut.samples[1].view = v1;  // sample 1 is at (320, 120), sample 0 at (200, 120): an edge
  const GazeLutIndex index(lut);
  double worst = 0.0;
  for (int k = 0; k <= 100; ++k) {
    const double t = k / 100.0;
    const Eigen::Vector3d v = index.query({200.0 + 120.0 * t, 120.0}).view;
    worst = std::max(worst, std::abs(std::acos(std::clamp(v.dot(v0), -1.0, 1.0)) - t * one));
  }
  EXPECT_LT(worst * 180.0 / std::numbers::pi, 1e-5);
  EXPECT_GT(worst * 180.0 / std::numbers::pi, 1e-6);  // the blend is not spherical: the bound is not vacuous
}

TEST(GazeLut, QueriesAtTheSamplesReturnTheSamples) {
  const GazeLut lut = grid_lut(9);
  const GazeLutIndex index(lut);
  for (const GazeLutSample& s : lut.samples) {
    const GazeLutIndex::Result r = index.query(s.pupil_px);
    ASSERT_TRUE(r.inside);
    EXPECT_LT((r.screen_px - s.screen_px).norm(), 1e-9);
    EXPECT_LT((r.view - s.view).norm(), 1e-12);
  }
}

TEST(GazeLut, OutsideTheHullIsFlaggedWithTheNearestValue) {
  const GazeLutIndex index(grid_lut(9));
  // Left of the hull (x = 200 edge, not jittered): the nearest hull point is (200, y).
  const GazeLutIndex::Result r = index.query({150.0, 250.0});
  EXPECT_FALSE(r.inside);
  EXPECT_LT((r.screen_px - screen_of({200.0, 250.0})).norm(), 1e-9);
  // Beyond a corner: the corner sample.
  const GazeLutIndex::Result c = index.query({500.0, 400.0});
  EXPECT_FALSE(c.inside);
  EXPECT_LT((c.screen_px - screen_of({440.0, 360.0})).norm(), 1e-9);
  EXPECT_NE(error_of([&] { index.query({std::nan(""), 1.0}); }), "");
}

TEST(GazeLut, TheFileRoundTripsAndTheHeadsetHashIsFnv1a) {
  const GazeLut lut = grid_lut(6);
  const std::string path = test::private_temp_dir() + "round_trip.lut";
  {
    std::ofstream out(path, std::ios::binary);
    out << encode_gaze_lut(lut);
  }
  const GazeLut back = read_gaze_lut(path, lut.headset_hash);
  EXPECT_EQ(back.eye, lut.eye);
  EXPECT_EQ(back.headset_hash, lut.headset_hash);
  EXPECT_EQ(back.wavelength_nm, lut.wavelength_nm);
  EXPECT_EQ(back.camera_px, lut.camera_px);
  EXPECT_EQ(back.screen_px, lut.screen_px);
  EXPECT_EQ(back.sampling, lut.sampling);
  ASSERT_EQ(back.samples.size(), lut.samples.size());
  for (size_t i = 0; i < lut.samples.size(); ++i) {
    EXPECT_EQ(back.samples[i].pupil_px, lut.samples[i].pupil_px);
    EXPECT_EQ(back.samples[i].screen_px, lut.samples[i].screen_px);
    EXPECT_EQ(back.samples[i].view, lut.samples[i].view);
  }
  EXPECT_EQ(back.triangles, lut.triangles);
  EXPECT_EQ(encode_gaze_lut(back), encode_gaze_lut(lut));
  // The CSV export: a header line, a column line, one row per sample and triangle, a column line.
  const std::string csv = gaze_lut_csv(lut);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'),
            static_cast<long>(3 + lut.samples.size() + lut.triangles.size()));
  EXPECT_NE(csv.find("eye right; headset 1234abcd5678ef01; wavelength_nm 850"), std::string::npos);
  // FNV-1a 64 reference values: "" → cbf29ce484222325, "a" → af63dc4c8601ec8c.
  const std::string a = test::private_temp_dir() + "a.txt", empty = test::private_temp_dir() + "empty.txt";
  std::ofstream(a) << "a";
  std::ofstream{empty};
  EXPECT_EQ(headset_file_hash(a), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(headset_file_hash(empty), 0xcbf29ce484222325ull);
  EXPECT_NE(error_of([] { headset_file_hash("/nonexistent/headset.json"); }).find("cannot read"),
            std::string::npos);
}

TEST(GazeLut, EachKindOfDamageHasItsOwnMessage) {
  const GazeLut lut = grid_lut(5);
  const std::string good = encode_gaze_lut(lut);
  const auto message = [&](const std::string& bytes, std::optional<std::uint64_t> hash = std::nullopt) {
    return error_of([&] { decode_gaze_lut(bytes, "x.lut", hash); });
  };
  const auto has = [](const std::string& m, const std::string& part) {
    return m.find(part) != std::string::npos && m.rfind("x.lut: ", 0) == 0;
  };
  EXPECT_EQ(message(good), "");
  EXPECT_TRUE(has(message(good.substr(0, good.size() - 5)), "truncated")) << message(good.substr(0, 100));
  EXPECT_TRUE(has(message(good.substr(0, 40)), "truncated"));
  EXPECT_TRUE(has(message(""), "truncated"));
  std::string magic = good;
  magic[0] = 'X';
  EXPECT_TRUE(has(message(magic), "not a gaze LUT file"));
  std::string version = good;
  version[8] = 2;
  EXPECT_TRUE(has(message(version), "format version 2, this reader knows version 1"));
  std::string corrupt = good;
  corrupt[good.size() - 30] = static_cast<char>(corrupt[good.size() - 30] ^ 0x10);
  EXPECT_TRUE(has(message(corrupt), "checksum"));
  EXPECT_TRUE(has(message(good + "xyz"), "3 bytes after the end"));
  EXPECT_TRUE(has(message(good, 42), "not for this headset"));
  // The stored checksum is the CRC-32 of everything after it (the bitwise reference gives the
  // standard check value CBF43926 for "123456789").
  EXPECT_EQ(crc32_bitwise("123456789", 0), 0xCBF43926u);
  EXPECT_EQ(good.substr(12, 4), with_crc(good).substr(12, 4));
  // Other units, with a valid checksum: refused by name.
  std::string units = good;
  units[72] = 'Q';  // the first byte of the units text
  EXPECT_TRUE(has(message(with_crc(units)), "its units are \"Qupil_px")) << message(with_crc(units));
  // Bad contents are refused when writing, with the same checks as reading.
  GazeLut bad_index = lut;
  bad_index.triangles[0][2] = 99;
  EXPECT_NE(error_of([&] { encode_gaze_lut(bad_index); }).find("names sample 99 of 25"), std::string::npos);
  GazeLut not_finite = lut;
  not_finite.samples[3].screen_px.x() = std::nan("");
  EXPECT_NE(error_of([&] { encode_gaze_lut(not_finite); }).find("sample 3 has a value that is not a finite"),
            std::string::npos);
  GazeLut not_unit = lut;
  not_unit.samples[2].view *= 2.0;
  EXPECT_NE(error_of([&] { encode_gaze_lut(not_unit); }).find("sample 2: view is not a unit vector"),
            std::string::npos);
  GazeLut flat = lut;
  flat.triangles[0] = {0, 1, 2};  // three samples on the first row
  EXPECT_NE(error_of([&] { encode_gaze_lut(flat); }).find("triangle 0 has no area"), std::string::npos);
  EXPECT_NE(error_of([] { read_gaze_lut("/nonexistent/gaze.lut"); }).find("cannot open"), std::string::npos);
}

}  // namespace
}  // namespace hmd::calib

namespace hmd::calib {
namespace {

const sim::Scene& bundled() {
  static const sim::Scene s = sim::load_scene_file(test::source_path("scenes/stengel2015.json"));
  return s;
}

TEST(GazeLutBuild, TheOnAxisEyeLooksAtTheDisplayCentre) {
  // Eye centre, lens axis and display centre all lie on x = 32, y = 0 mm: without kappa, the eye
  // looking straight ahead sees the display's central point, pixel (319.5, 399.5) of 640 × 800.
  sim::Scene s = bundled();
  s.eye.kappa_horizontal = s.eye.kappa_vertical = 0.0;
  std::string why;
  const std::optional<GazeLutSample> g = trace_gaze_sample(s, {}, why);
  ASSERT_TRUE(g) << why;
  EXPECT_NEAR(g->screen_px.x(), 319.5, 1e-9);
  EXPECT_NEAR(g->screen_px.y(), 399.5, 1e-9);
  EXPECT_NEAR(g->view.dot(Eigen::Vector3d(0, 0, -1)), 1.0, 1e-12);
  // With kappa the visual axis turns, and the display point moves off the centre.
  const std::optional<GazeLutSample> k = trace_gaze_sample(bundled(), {}, why);
  ASSERT_TRUE(k) << why;
  EXPECT_GT((k->screen_px - g->screen_px).norm(), 10.0);
}

TEST(GazeLutBuild, DelaunayTrianglesAreCounterClockwiseWithEmptyCircumcircles) {
  std::vector<Eigen::Vector2d> points;
  core::Rng rng(11, 0);
  for (int i = 0; i < 300; ++i) points.emplace_back(640.0 * rng.uniform(), 480.0 * rng.uniform());
  const auto triangles = delaunay_triangles(points);
  ASSERT_GT(triangles.size(), 500u);  // 2n − 2 − hull vertices for n points in general position
  for (const auto& t : triangles) {
    const Eigen::Vector2d a = points[t[0]], b = points[t[1]], c = points[t[2]];
    const Eigen::Vector2d ab = b - a, ac = c - a;
    ASSERT_GT(ab.x() * ac.y() - ab.y() * ac.x(), 0.0);
    // The circumcircle holds no other point (to float rounding: Subdiv2D works in float).
    const double d = 2.0 * (ab.x() * ac.y() - ab.y() * ac.x());
    const Eigen::Vector2d centre =
        a + Eigen::Vector2d(ac.y() * ab.squaredNorm() - ab.y() * ac.squaredNorm(),
                            ab.x() * ac.squaredNorm() - ac.x() * ab.squaredNorm()) /
                d;
    const double r = (a - centre).norm();
    for (const Eigen::Vector2d& p : points) EXPECT_GT((p - centre).norm(), r - 1e-3 * std::max(r, 1.0));
  }
}

TEST(GazeLutBuild, TheBundledHeadsetMeetsTheInterpolationGoals) {
  // 1300 rotations over the 40° disc; those whose visual axis misses the lens (the eye looks at
  // the holder) are left out. Then 400 held-out rotations, queried at their exact pupil centres:
  // the goals, median ≤ 0.05° and maximum ≤ 0.2°, over those inside the table.
  LutBuildReport report;
  const GazeLut lut = build_gaze_lut(bundled(), 7, {}, &report);
  EXPECT_EQ(report.requested, 1300);
  EXPECT_GT(report.kept, 600);
  EXPECT_EQ(static_cast<int>(report.dropped.size()), report.requested - report.kept);
  const GazeLutIndex index(lut);
  // The round trip at the samples themselves is exact.
  for (const GazeLutSample& s : lut.samples) {
    const GazeLutIndex::Result r = index.query(s.pupil_px);
    ASSERT_TRUE(r.inside);
    ASSERT_LT((r.screen_px - s.screen_px).norm(), 1e-9);
  }
  const LutCheck check = check_gaze_lut(bundled(), index, {}, 400);
  EXPECT_GT(check.points.size(), 150u);
  EXPECT_LE(check.median_deg, 0.05);
  EXPECT_LE(check.max_deg, 0.2);
  EXPECT_GT(check.max_deg, 0.0);  // the held-out rotations are not samples
}

}  // namespace
}  // namespace hmd::calib

namespace hmd::calib {
namespace {

TEST(GazeEval, TheSolvedRotationLooksAtTheTarget) {
  const LutBuildOptions o;
  for (const Eigen::Vector2d& target : {Eigen::Vector2d(319.5, 399.5), Eigen::Vector2d(250.0, 300.0)}) {
    const std::optional<Rotation> r = rotation_for_target(bundled(), target, o);
    ASSERT_TRUE(r) << target.transpose();
    std::string why;
    const std::optional<GazeLutSample> s = trace_gaze_sample(posed(bundled(), *r), o, why);
    ASSERT_TRUE(s) << why;
    EXPECT_LT((s->screen_px - target).norm(), 1e-3);
  }
  // A point of the panel the eye cannot see through the lens (its corner) is not reached.
  EXPECT_FALSE(rotation_for_target(bundled(), {0.0, 0.0}, o));
}

TEST(GazeEval, RenderedTargetsTrackThroughTheTableToTheScreen) {
  // A few targets end to end (1 spp renders with sensor noise): each frame's pupil is found, and the
  // issue's median goal (≤ 0.3°) holds on these central ones.
  LutBuildOptions lo;
  lo.samples = 400;
  const GazeLutIndex lut(build_gaze_lut(bundled(), 1, lo));
  GazeEvalOptions o;
  o.targets = 4;
  o.lut = lo;
  const GazeEvaluation e = evaluate_gaze(bundled(), lut, o);
  ASSERT_GE(e.targets.size(), 4u);
  EXPECT_EQ(e.lost, 0);
  EXPECT_LE(e.median_deg, 0.3);
  for (const GazeTarget& t : e.targets) {
    ASSERT_TRUE(t.screen_px);
    EXPECT_NEAR(t.screen_error_px, (*t.screen_px - t.target_px).norm(), 1e-12);
  }
  const cv::Mat heat = draw_gaze_errors(e, 640, 800);
  EXPECT_EQ(heat.size(), cv::Size(640, 800));
}

}  // namespace
}  // namespace hmd::calib

namespace hmd::calib {
namespace {

TEST(GazeLutBuild, TheLeftEyeSceneIsTheRightOneMirrored) {
  // scenes/stengel2015-left.json mirrors the headset in x = 0. An eye turned by (yaw, pitch) on the
  // right maps to (−yaw, pitch) on the left, kappa (nasal) included: the camera image and the display
  // point mirror about the images' vertical centre lines, x → (W − 1) − x (pixel centres at integers).
  const sim::Scene left = sim::load_scene_file(test::source_path("scenes/stengel2015-left.json"));
  const LutBuildOptions o;
  for (const Rotation& r : {Rotation{0.0, 0.0}, Rotation{12.0, -7.0}, Rotation{-15.0, 10.0}}) {
    std::string why;
    const auto a = trace_gaze_sample(posed(bundled(), r), o, why);
    const auto b = trace_gaze_sample(posed(left, {-r.yaw_deg, r.pitch_deg}), o, why);
    ASSERT_TRUE(a && b) << why;
    EXPECT_NEAR(b->pupil_px.x(), 639.0 - a->pupil_px.x(), 1e-6);
    EXPECT_NEAR(b->pupil_px.y(), a->pupil_px.y(), 1e-6);
    EXPECT_NEAR(b->screen_px.x(), 639.0 - a->screen_px.x(), 1e-6);
    EXPECT_NEAR(b->screen_px.y(), a->screen_px.y(), 1e-6);
    EXPECT_NEAR(b->view.x(), -a->view.x(), 1e-12);
  }
  EXPECT_EQ(build_gaze_lut(left, 0, {}).eye, LutEye::kLeft);
}

}  // namespace
}  // namespace hmd::calib
