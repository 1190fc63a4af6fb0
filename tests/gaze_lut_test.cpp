// The gaze LUT file and its interpolation (hmd/gaze_lut/gaze_lut.hpp). This test links hmd::gaze_lut
// alone, as a tracker that embeds the reader does.
#include "hmd/gaze_lut/gaze_lut.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "hmd/core/error.hpp"
#include "hmd/core/random.hpp"
#include "test_support.hpp"

namespace hmd::gaze_lut {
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
  // A directory opens but cannot be read: an error, not the empty file's hash.
  const std::string dir = test::private_temp_dir();
  EXPECT_NE(error_of([&] { headset_file_hash(dir); }).find("cannot read"), std::string::npos);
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
  // Text that would steer a terminal (an OSC title, a colour, a newline) or is not UTF-8: refused
  // when writing and, with a valid checksum, when reading.
  for (const std::string& text : {std::string("\x1b]0;owned\x07"), std::string("red \x1b[31m"), std::string("a\nb"),
                                 std::string("\xff\xfe")}) {
    GazeLut hostile = lut;
    hostile.sampling = text;
    EXPECT_NE(error_of([&] { encode_gaze_lut(hostile); }).find("is not printable"), std::string::npos);
    hostile.sampling = std::string(text.size(), 'x');
    std::string bytes = encode_gaze_lut(hostile);
    bytes.replace(bytes.find(hostile.sampling), text.size(), text);
    const std::string m = message(with_crc(bytes));
    EXPECT_TRUE(has(m, "is not printable")) << m;
    EXPECT_EQ(m.find('\x1b'), std::string::npos) << "the message itself carries the escape";
  }
}

// Memory bounded before allocation (issue 20): 20000 copies of one triangle (a 240 KB file with a valid
// CRC) made the cell index grow as triangles × cells (2.4 GB); slivers that each cross the table pass
// the overlap check but are refused by the bound on the index's size.
TEST(GazeLut, OverlappingTrianglesAndIndexFloodsAreRefused) {
  GazeLut copies = grid_lut(5);
  copies.triangles.assign(20000, {0, 4, 24});  // the table's corners: each copy covers half of it
  EXPECT_NE(error_of([&] { encode_gaze_lut(copies); }).find("the triangles overlap: their areas sum to"),
            std::string::npos);
  // Slivers: a column of samples along the left edge, each joined to the far right corner.
  GazeLut slivers = grid_lut(2);
  slivers.samples.resize(2);  // (200, 120) and (440, 120)
  slivers.triangles.clear();
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector2d p(200.0, 120.0 + 0.08 * (i + 1));
    slivers.samples.push_back({p, screen_of(p), view_of(p)});
  }
  for (std::uint32_t i = 2; i + 1 < slivers.samples.size(); ++i) slivers.triangles.push_back({i, i + 1, 1});
  // A fan without overlap, refused by the same check() that reading a file runs.
  EXPECT_NE(error_of([&] { encode_gaze_lut(slivers); }).find("index cells in total"), std::string::npos);
  // The committed-size grid is indexed as before.
  EXPECT_NO_THROW(GazeLutIndex(grid_lut(9)));
  // Found by fuzzing (gaze_lut, a 740-byte file): a table far longer than wide had one index cell
  // a pixel of its length, 10^6 cells for one triangle (4 MB and 1.9 s under ASan). Now the cells
  // follow the triangles: at most 4.5 a triangle, 1.2 kB of index a triangle and 300 bytes.
  GazeLut needle = grid_lut(2);
  needle.samples.resize(3);
  needle.samples[0].pupil_px = {0.0, 0.0};
  needle.samples[1].pupil_px = {1e6, 0.0};
  needle.samples[2].pupil_px = {1e6, 1e-3};
  needle.triangles = {{0, 1, 2}};
  const GazeLutIndex index(needle);
  EXPECT_LT(index.index_bytes(), 1200u + 300u);
  EXPECT_TRUE(index.query({9e5, 0.5e-3 * 0.9}).inside);
}

}  // namespace
}  // namespace hmd::gaze_lut
