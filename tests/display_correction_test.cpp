// The embeddable display-correction reader (gaze_lut/display_correction.hpp), linked alone.
#include "hmd/gaze_lut/display_correction.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "hmd/core/error.hpp"

namespace hmd::gaze_lut {
namespace {

/// A correction whose texture coordinates are an affine map of the display coordinate per colour,
/// and (with gaze) shifted by a bilinear function of yaw and pitch.
DisplayCorrection affine(int n, bool gaze) {
  DisplayCorrection c;
  c.eye = "right";
  c.headset_hash = 0x0123456789abcdefULL;
  c.display_mm = {60.3, 75.4};
  c.display_px = {640, 800};
  c.wavelengths_nm = {610, 540, 465};
  c.fov = {-0.6, 0.65, 0.62, -0.61};
  const auto fill = [&](double shift) {
    CorrectionMesh m;
    m.columns = n;
    m.rows = n + 2;
    // A graded grid: denser towards the right and the bottom.
    for (int i = 0; i < m.columns; ++i) m.xs.push_back(std::sqrt(static_cast<double>(i) / (m.columns - 1)));
    for (int j = 0; j < m.rows; ++j) m.ys.push_back(std::pow(static_cast<double>(j) / (m.rows - 1), 0.7));
    for (int j = 0; j < m.rows; ++j)
      for (int i = 0; i < m.columns; ++i) {
        const double x = m.xs[static_cast<size_t>(i)], y = m.ys[static_cast<size_t>(j)];
        for (int ch = 0; ch < 3; ++ch) {
          m.uv.push_back(0.1 + (0.8 + 0.01 * ch) * x + 0.05 * y + shift);
          m.uv.push_back(0.05 - 0.02 * x + (0.9 - 0.01 * ch) * y - shift);
        }
        m.visible.push_back((i + j) % 3 ? 1 : 0);
      }
    return m;
  };
  c.mesh = fill(0.0);
  if (gaze) {
    c.gaze_yaw_deg = {-30, 0, 30};
    c.gaze_pitch_deg = {-20, 20};
    for (double p : c.gaze_pitch_deg)
      for (double y : c.gaze_yaw_deg) c.gaze_meshes.push_back(fill(1e-3 * y + 2e-3 * p + 1e-5 * y * p));
  }
  return c;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return {};
}

TEST(DisplayCorrection, TheTrianglesReproduceAnAffineMapExactly) {
  const DisplayCorrectionQuery q(affine(9, false));
  for (const Eigen::Vector2d& d : {Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(0.37, 0.81), Eigen::Vector2d(1.0, 1.0),
                                   Eigen::Vector2d(0.999, 0.0013)}) {
    const auto uv = q.uv(d);
    for (int ch = 0; ch < 3; ++ch) {
      EXPECT_NEAR(uv[ch].x(), 0.1 + (0.8 + 0.01 * ch) * d.x() + 0.05 * d.y(), 1e-14);
      EXPECT_NEAR(uv[ch].y(), 0.05 - 0.02 * d.x() + (0.9 - 0.01 * ch) * d.y(), 1e-14);
    }
  }
  // Outside the panel: clamped to its edge.
  EXPECT_NEAR(q.uv({-0.5, 0.5})[1].x(), q.uv({0.0, 0.5})[1].x(), 1e-15);
  EXPECT_NE(error_of([&] { q.uv({std::nan(""), 0.5}); }), "");
}

TEST(DisplayCorrection, TheGazeBlendIsBilinearOverTheGazeGrid) {
  const DisplayCorrectionQuery q(affine(5, true));
  const Eigen::Vector2d d(0.3, 0.6);
  const double base = q.uv(d)[0].x();
  for (const auto& [yaw, pitch] : std::vector<std::pair<double, double>>{{-30, -20}, {0, 20}, {15, 0}, {-7.5, 5}}) {
    // Bilinear in each cell: exact for the shift 1e-3 yaw + 2e-3 pitch + 1e-5 yaw pitch.
    EXPECT_NEAR(q.uv(d, yaw, pitch)[0].x() - base, 1e-3 * yaw + 2e-3 * pitch + 1e-5 * yaw * pitch, 1e-12)
        << yaw << ", " << pitch;
  }
  // Beyond the grid: clamped to it.
  EXPECT_NEAR(q.uv(d, 60, 40)[0].x(), q.uv(d, 30, 20)[0].x(), 1e-15);
  EXPECT_NE(error_of([&] { DisplayCorrectionQuery(affine(5, false)).uv(d, 0, 0); }), "");
}

/// A correction on a graded 9 × 11 grid whose texture coordinates are a polynomial of the display
/// point of degree 3 in x and in y, shifted over a 5 × 5 gaze grid by shift(yaw, pitch).
DisplayCorrection polynomial(const std::function<double(double, double)>& shift) {
  DisplayCorrection c = affine(9, false);
  const auto field = [](double x, double y, int ch) {
    return Eigen::Vector2d(0.1 + 0.8 * x + 0.3 * x * x * x - 0.2 * x * x * y + 0.01 * ch * y * y * y,
                           0.05 + 0.9 * y - 0.1 * x * y * y + 0.05 * x * x * x * y * y * y);
  };
  const auto fill = [&](CorrectionMesh& m, double s) {
    for (int j = 0; j < m.rows; ++j)
      for (int i = 0; i < m.columns; ++i)
        for (int ch = 0; ch < 3; ++ch) {
          const Eigen::Vector2d uv = field(m.xs[static_cast<size_t>(i)], m.ys[static_cast<size_t>(j)], ch);
          const size_t k = 6 * (static_cast<size_t>(j) * m.columns + i) + 2 * ch;
          m.uv[k] = uv.x() + s;
          m.uv[k + 1] = uv.y() - s;
        }
    std::fill(m.visible.begin(), m.visible.end(), 1);
  };
  fill(c.mesh, 0.0);
  c.gaze_yaw_deg = c.gaze_pitch_deg = {-30, -15, 0, 15, 30};
  for (double p : c.gaze_pitch_deg)
    for (double y : c.gaze_yaw_deg) {
      CorrectionMesh m = c.mesh;
      fill(m, shift(y, p));
      c.gaze_meshes.push_back(std::move(m));
    }
  return c;
}

TEST(DisplayCorrection, TheCubicReadReproducesACubicOnAGradedGrid) {
  const DisplayCorrection c = polynomial([](double, double) { return 0.0; });
  const DisplayCorrectionQuery cubic(c, MeshInterpolation::kCubic), linear(c);
  double linear_error = 0.0;
  for (const Eigen::Vector2d& d : {Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(0.37, 0.81), Eigen::Vector2d(0.03, 0.5),
                                   Eigen::Vector2d(0.999, 0.0013), Eigen::Vector2d(0.61, 0.97)}) {
    const auto uv = cubic.uv(d);
    const double x = d.x(), y = d.y();
    for (int ch = 0; ch < 3; ++ch) {
      const Eigen::Vector2d want(0.1 + 0.8 * x + 0.3 * x * x * x - 0.2 * x * x * y + 0.01 * ch * y * y * y,
                                 0.05 + 0.9 * y - 0.1 * x * y * y + 0.05 * x * x * x * y * y * y);
      EXPECT_LT((uv[ch] - want).norm(), 1e-13) << x << ", " << y;  // Lagrange is exact to degree 3 a side
      linear_error = std::max(linear_error, (linear.uv(d)[ch] - want).norm());
    }
  }
  EXPECT_GT(linear_error, 1e-4);  // the triangles are not: the check would see a linear read
  EXPECT_NEAR(cubic.uv({-0.5, 1.5})[1].x(), cubic.uv({0.0, 1.0})[1].x(), 1e-15);  // clamped to the grid
}

TEST(DisplayCorrection, TheCubicGazeBlendLeavesOutAMeshThatDoesNotSeeThePoint) {
  // Cubic in pitch, quadratic in yaw: the 4 x 4 cubic blend is exact, and so is a 3-node stencil in yaw.
  const auto shift = [](double yaw, double pitch) {
    return 1e-3 * yaw + 2e-5 * yaw * yaw + 3e-3 * pitch - 1e-6 * pitch * pitch * pitch + 1e-7 * yaw * yaw * pitch;
  };
  DisplayCorrection c = polynomial(shift);
  const Eigen::Vector2d d(0.42, 0.57);
  const double base = DisplayCorrectionQuery(c, MeshInterpolation::kCubic).uv(d)[2].x(),
               linear_base = DisplayCorrectionQuery(c).uv(d)[2].x();
  for (const auto& [yaw, pitch] : std::vector<std::pair<double, double>>{{5, 7}, {-22, 28}, {30, -30}, {-3, -11}}) {
    EXPECT_NEAR(DisplayCorrectionQuery(c, MeshInterpolation::kCubic).uv(d, yaw, pitch)[2].x() - base, shift(yaw, pitch), 1e-12)
        << yaw << ", " << pitch;
  }
  // The mesh at yaw −15°, pitch 0 does not see the point and holds nonsense there: at yaw 5° every
  // 4-node stencil in yaw holds it, so the blend takes yaw 0, 15, 30 (exact for this field).
  CorrectionMesh& hidden = c.gaze_meshes[2 * 5 + 1];
  const MeshCell cell = locate_cell(hidden, d);
  hidden.visible[static_cast<size_t>(cell.row) * hidden.columns + cell.column] = 0;
  for (double& v : hidden.uv) v += 0.5;
  const DisplayCorrectionQuery cubic(c, MeshInterpolation::kCubic), linear(c);
  EXPECT_NEAR(cubic.uv(d, 5, 7)[2].x() - base, shift(5, 7), 1e-12);
  EXPECT_GT(std::abs(linear.uv(d, 5, 7)[2].x() - linear_base - shift(5, 7)), 1e-4);  // bilinear is not exact here
  // Quadratic in both, the mesh at yaw 15°, pitch 0 hidden: at (5°, 7°) every stencil that holds
  // both the yaw's and the pitch's interval takes it, so the blend holds the pitch (4 nodes) and
  // reaches the yaw from one side (−30°, −15°, 0: exact for a quadratic).
  const auto quadratic = [](double yaw, double pitch) {
    return 1e-3 * yaw + 2e-5 * yaw * yaw + 3e-3 * pitch - 1e-5 * pitch * pitch;
  };
  DisplayCorrection q = polynomial(quadratic);
  CorrectionMesh& far = q.gaze_meshes[2 * 5 + 3];
  for (size_t v = 0; v < far.visible.size(); ++v) {
    far.visible[v] = 0;
    for (int k = 0; k < 6; ++k) far.uv[6 * v + static_cast<size_t>(k)] += 0.5;
  }
  EXPECT_NEAR(DisplayCorrectionQuery(q, MeshInterpolation::kCubic).uv(d, 5, 7)[2].x() - base, quadratic(5, 7),
              1e-12);
}

/// A correction whose eye pose moves the display point an aim lands on by a cubic of the gaze:
/// display = 0.5 + 0.4 aim + drift(yaw, pitch) (per colour the same), view tangent = 1.3 aim. Its
/// gaze meshes (9 × 11, uniform) hold the exact texture coordinates, its forward maps (9 × 9 aims
/// over ±1.6) the exact landings; both are read exactly by cubic Lagrange.
Eigen::Vector2d drift(double yaw, double pitch) {
  return {1e-3 * yaw + 2e-5 * yaw * yaw, -2e-3 * pitch + 1e-7 * pitch * pitch * pitch};
}
DisplayCorrection swim(bool forward) {
  DisplayCorrection c = affine(9, false);
  const auto uv_at = [&](const Eigen::Vector2d& display, double yaw, double pitch) {
    return c.fov.uv_of_tangent(1.3 * (display - Eigen::Vector2d::Constant(0.5) - drift(yaw, pitch)) / 0.4);
  };
  c.gaze_yaw_deg = c.gaze_pitch_deg = {-30, -15, 0, 15, 30};
  for (double pitch : c.gaze_pitch_deg)
    for (double yaw : c.gaze_yaw_deg) {
      CorrectionMesh m = c.mesh;
      for (size_t v = 0; v < m.visible.size(); ++v) {
        const Eigen::Vector2d uv = uv_at(
            {m.xs[v % static_cast<size_t>(m.columns)], m.ys[v / static_cast<size_t>(m.columns)]}, yaw, pitch);
        for (int ch = 0; ch < 3; ++ch) {
          m.uv[6 * v + 2 * static_cast<size_t>(ch)] = uv.x();
          m.uv[6 * v + 2 * static_cast<size_t>(ch) + 1] = uv.y();
        }
        m.visible[v] = 1;
      }
      c.gaze_meshes.push_back(std::move(m));
    }
  if (!forward) return c;
  ForwardMaps& f = c.gaze_forward;
  f.nodes = 9;
  f.aim_range = {-1.6, 1.6, -1.6, 1.6};
  for (double pitch : c.gaze_pitch_deg)
    for (double yaw : c.gaze_yaw_deg) {
      std::vector<double> map;
      for (int j = 0; j < f.nodes; ++j)
        for (int i = 0; i < f.nodes; ++i) {
          const Eigen::Vector2d aim(-1.6 + 3.2 * i / (f.nodes - 1), -1.6 + 3.2 * j / (f.nodes - 1));
          const Eigen::Vector2d at = Eigen::Vector2d::Constant(0.5) + 0.4 * aim + drift(yaw, pitch),
                                t = 1.3 * aim;
          for (int ch = 0; ch < 3; ++ch) map.insert(map.end(), {at.x(), at.y(), t.x(), t.y()});
        }
      f.values.push_back(std::move(map));
    }
  return c;
}

TEST(DisplayCorrection, WhereAGazeMeshDoesNotSeeThePointTheForwardMapsAreInverted) {
  const Eigen::Vector2d d(0.42, 0.57);
  const auto exact = [&](double yaw, double pitch) {
    const DisplayCorrection c = swim(false);
    return c.fov.uv_of_tangent(1.3 * (d - Eigen::Vector2d::Constant(0.5) - drift(yaw, pitch)) / 0.4);
  };
  // The mesh at yaw 0, pitch 15° does not see the point and holds nonsense round it: the blend at
  // pitch 7° takes fewer pitch nodes without forward maps (not exact for a cubic in pitch), and with
  // them inverts the 4 × 4 gaze nodes' maps (exact: to Newton's 1e-10 of the display).
  const auto hide = [&](DisplayCorrection c) {
    CorrectionMesh& hidden = c.gaze_meshes[3 * 5 + 2];
    for (size_t v = 0; v < hidden.visible.size(); ++v) {
      const double x = hidden.xs[v % static_cast<size_t>(hidden.columns)],
                   y = hidden.ys[v / static_cast<size_t>(hidden.columns)];
      if (std::abs(x - d.x()) < 0.3 && std::abs(y - d.y()) < 0.3) {
        hidden.visible[v] = 0;
        for (int k = 0; k < 6; ++k) hidden.uv[6 * v + static_cast<size_t>(k)] += 0.5;
      }
    }
    return c;
  };
  const DisplayCorrectionQuery with(hide(swim(true)), MeshInterpolation::kCubic),
      without(hide(swim(false)), MeshInterpolation::kCubic);
  for (const auto& [yaw, pitch] : std::vector<std::pair<double, double>>{{5, 7}, {-3, 11}, {2, 22}}) {
    for (int ch = 0; ch < 3; ++ch)
      EXPECT_LT((with.uv(d, yaw, pitch)[ch] - exact(yaw, pitch)).norm(), 1e-8) << yaw << ", " << pitch;
    EXPECT_GT((without.uv(d, yaw, pitch)[1] - exact(yaw, pitch)).norm(), 1e-6) << yaw << ", " << pitch;
  }
  // Where every mesh sees the point, the meshes are blended (exact here too), maps or not.
  EXPECT_LT((with.uv({0.1, 0.1}, 5, 7)[0] -
             DisplayCorrectionQuery(swim(false), MeshInterpolation::kCubic).uv({0.1, 0.1}, 5, 7)[0])
                .norm(),
            1e-12);
}

TEST(DisplayCorrection, TheFileRoundTripsToItsStatedPrecision) {
  const DisplayCorrection c = affine(7, true);
  const DisplayCorrection back = decode_display_correction(encode_display_correction(c), "test.json");
  EXPECT_EQ(back.eye, c.eye);
  EXPECT_EQ(back.headset_hash, c.headset_hash);
  EXPECT_EQ(back.display_px, c.display_px);
  EXPECT_EQ(back.gaze_yaw_deg, c.gaze_yaw_deg);
  ASSERT_EQ(back.mesh.uv.size(), c.mesh.uv.size());
  EXPECT_EQ(back.mesh.visible, c.mesh.visible);
  for (size_t k = 0; k < c.mesh.uv.size(); ++k) EXPECT_NEAR(back.mesh.uv[k], c.mesh.uv[k], 0.5e-7);  // rounded to 1e-7
  for (size_t i = 0; i < c.mesh.xs.size(); ++i) EXPECT_NEAR(back.mesh.xs[i], c.mesh.xs[i], 0.25e-7);  // x_ndc / 2
  ASSERT_EQ(back.mesh.ys.size(), c.mesh.ys.size());
  EXPECT_EQ(back.gaze_meshes[1].ys, back.mesh.ys);
  ASSERT_EQ(back.gaze_meshes.size(), c.gaze_meshes.size());
  for (size_t m = 0; m < c.gaze_meshes.size(); ++m)
    for (size_t k = 0; k < c.gaze_meshes[m].uv.size(); ++k)  // float32: half an ulp at ≤ 2
      EXPECT_NEAR(back.gaze_meshes[m].uv[k], c.gaze_meshes[m].uv[k], 1.2e-7);
  EXPECT_EQ(encode_display_correction(back), encode_display_correction(decode_display_correction(
                                                  encode_display_correction(back), "again.json")));
  const DisplayCorrection s = swim(true);
  const ForwardMaps f = decode_display_correction(encode_display_correction(s), "forward.json").gaze_forward;
  EXPECT_EQ(f.nodes, s.gaze_forward.nodes);
  EXPECT_EQ(f.aim_range, s.gaze_forward.aim_range);
  ASSERT_EQ(f.values.size(), s.gaze_forward.values.size());
  for (size_t m = 0; m < f.values.size(); ++m)
    for (size_t k = 0; k < f.values[m].size(); ++k)  // float32: half an ulp at ≤ 4
      EXPECT_NEAR(f.values[m][k], s.gaze_forward.values[m][k], 2.4e-7);
}

TEST(DisplayCorrection, DamagedFilesNameTheField) {
  const std::string good = encode_display_correction(affine(4, true));
  const auto damaged = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    t.replace(at, from.size(), to);
    return error_of([&] { decode_display_correction(t, "bad.json"); });
  };
  EXPECT_NE(damaged("display-correction/1", "display-correction/9").find("/format"), std::string::npos);
  EXPECT_NE(damaged("\"right\"", "\"middle\"").find("/eye"), std::string::npos);
  EXPECT_NE(damaged("\"columns\": 4", "\"columns\": 5").find("/mesh/vertices"), std::string::npos);
  EXPECT_NE(damaged("\"uv_f32le_base64\": \"", "\"uv_f32le_base64\": \"!").find("uv_f32le_base64"), std::string::npos);
  EXPECT_NE(damaged("\"headset_hash\": \"0123", "\"headset_hash\": \"x123").find("/headset_hash"), std::string::npos);
  EXPECT_NE(damaged("\"angle_left\": -0.6", "\"angle_left\": 0.9").find("fov_rad"), std::string::npos);
  // One vertex's x moved off its column's: not a grid any more.
  nlohmann::json off = nlohmann::json::parse(good);
  off["mesh"]["vertices"][8 * 5] = 0.123;  // row 1, column 1 of 4
  EXPECT_NE(error_of([&] { decode_display_correction(off.dump(), "off.json"); }).find("form a grid"), std::string::npos);
  EXPECT_NE(error_of([] { decode_display_correction("{", "cut.json"); }).find("cut.json"), std::string::npos);
  nlohmann::json forward = nlohmann::json::parse(encode_display_correction(swim(true)));
  forward["gaze"]["forward"]["maps_f32le_base64"].erase(3);
  EXPECT_NE(error_of([&] {
              decode_display_correction(forward.dump(), "f.json");
            }).find("/gaze/forward/maps_f32le_base64"),
            std::string::npos);
  forward = nlohmann::json::parse(encode_display_correction(swim(true)));
  forward["gaze"]["forward"]["aim_range"] = {1.0, -1.0, -1.0, 1.0};
  EXPECT_NE(
      error_of([&] { decode_display_correction(forward.dump(), "f.json"); }).find("/gaze/forward/aim_range"),
      std::string::npos);
}

}  // namespace
}  // namespace hmd::gaze_lut
