#include "hmd/sim/target_capture.hpp"

#include <cmath>
#include <numbers>

#include <tbb/parallel_for.h>

#include "hmd/core/error.hpp"
#include "hmd/core/random.hpp"

namespace hmd::sim {

std::string PlanarTarget::validate() const {
  if (columns < 2 || rows < 2 || columns > 100 || rows > 100)
    return "the grid needs 2 to 100 features along each side";
  if (kind == Kind::checkerboard && (columns + rows) % 2 == 0)
    return "a checkerboard needs one odd and one even count of inner corners (else its orientation is "
           "ambiguous)";
  if (!(pitch > 0.0) || !std::isfinite(pitch)) return "pitch_mm must be > 0";
  if (kind == Kind::circles && !(circle_radius > 0.0 && circle_radius < 0.45 * pitch))
    return "the circle radius must lie within (0, 0.45 pitch)";
  if (!(black >= 0.0 && black < white && white <= 1.0)) return "need 0 <= black < white <= 1";
  return "";
}

std::vector<optics::Vec3> PlanarTarget::features() const {
  std::vector<optics::Vec3> out;
  out.reserve(static_cast<size_t>(columns) * rows);
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < columns; ++i) out.emplace_back(i * pitch, j * pitch, 0.0);
  return out;
}

std::array<double, 4> PlanarTarget::extent() const {
  // A checkerboard's squares reach one pitch beyond the outer corners; then a white border of a pitch.
  const double pad = kind == Kind::checkerboard ? 2.0 * pitch : pitch;
  return {-pad, (columns - 1) * pitch + pad, -pad, (rows - 1) * pitch + pad};
}

double PlanarTarget::reflectance(double x, double y) const {
  const std::array<double, 4> e = extent();
  if (x < e[0] || x > e[1] || y < e[2] || y > e[3]) return black;
  if (kind == Kind::checkerboard) {
    const double i = std::floor(x / pitch), j = std::floor(y / pitch);
    if (i < -1 || i >= columns || j < -1 || j >= rows) return white;  // the border
    return std::fmod(std::abs(i + j), 2.0) == 0.0 ? black : white;
  }
  const double i = std::round(x / pitch), j = std::round(y / pitch);
  if (i < 0 || i >= columns || j < 0 || j >= rows) return white;
  return std::hypot(x - i * pitch, y - j * pitch) <= circle_radius ? black : white;
}

PlanarTarget::Kind PlanarTarget::parse_kind(const std::string& name) {
  if (name == "checkerboard") return Kind::checkerboard;
  if (name == "circles") return Kind::circles;
  throw ParameterError("pattern", "expected checkerboard or circles, got \"" + name + "\"");
}

std::string PlanarTarget::kind_name() const {
  return kind == Kind::checkerboard ? "checkerboard" : "circles";
}

std::string PlanarTarget::describe() const {
  return std::to_string(columns) + "x" + std::to_string(rows) +
         (kind == Kind::checkerboard ? " checkerboard" : " circle grid");
}

SensorImage capture_target(const EyeCamera& camera, double wavelength_nm, const PlanarTarget& target,
                           const Pose& camera_from_target, std::uint64_t seed, int samples_per_axis,
                           double white_level) {
  const optics::Camera& cam = camera.intrinsics;
  const Sensor& s = camera.sensor;
  // Even light: the paper's radiance is (E/π)·ρ; pick E so white paper gives white_level of full scale.
  const double white_radiance =
      white_level * s.full_well_e / s.gain / electrons_per_radiance(s, wavelength_nm);
  const Pose target_from_camera = camera_from_target.inverse();
  const int n = samples_per_axis;
  std::vector<float> radiance(static_cast<size_t>(cam.width) * cam.height, 0.0f);
  tbb::parallel_for(0, cam.height, [&](int y) {
    for (int x = 0; x < cam.width; ++x) {
      double sum = 0.0;
      for (int sy = 0; sy < n; ++sy) {
        for (int sx = 0; sx < n; ++sx) {
          const optics::Vec2 p(x + (sx + 0.5) / n - 0.5, y + (sy + 0.5) / n - 0.5);
          const std::optional<optics::Vec3> d = cam.unproject(p);
          if (!d) continue;
          const optics::Vec3 o_t = target_from_camera.translation();
          const optics::Vec3 d_t = target_from_camera.linear() * *d;
          if (d_t.z() == 0.0) continue;
          const double along = -o_t.z() / d_t.z();
          if (!(along > 0.0)) continue;
          const optics::Vec3 hit = o_t + along * d_t;
          sum += target.reflectance(hit.x(), hit.y());
        }
      }
      radiance[static_cast<size_t>(y) * cam.width + x] =
          static_cast<float>(white_radiance * sum / (n * n) / target.white);
    }
  });
  Scene scene;
  scene.camera = camera;
  scene.wavelength_nm = wavelength_nm;
  return expose(scene, radiance, seed);
}

std::vector<Pose> calibration_views(const optics::Camera& camera, const PlanarTarget& target, int count,
                                    std::uint64_t seed) {
  const std::array<double, 4> e = target.extent();
  const optics::Vec3 centre_in_target(0.5 * (e[0] + e[1]), 0.5 * (e[2] + e[3]), 0.0);
  const double board_width = e[1] - e[0];
  constexpr double kDeg = std::numbers::pi / 180.0;
  std::vector<Pose> views;
  for (int v = 0; v < count; ++v) {
    core::Rng rng(seed, 0x7A26E7ull * 1000003ull + static_cast<std::uint64_t>(v));
    for (int attempt = 0;; ++attempt) {
      if (attempt == 10000)
        throw InputError("the calibration target cannot be placed wholly inside the camera's view");
      const double span = 0.4 + 0.35 * rng.uniform();
      const double distance = camera.fx * board_width / (span * camera.width);
      const optics::Vec2 at(camera.width * (0.15 + 0.7 * rng.uniform()),
                            camera.height * (0.15 + 0.7 * rng.uniform()));
      const std::optional<optics::Vec3> dir = camera.unproject(at);
      if (!dir) continue;
      const double axis_angle = 2.0 * std::numbers::pi * rng.uniform();
      const double tilt = 55.0 * kDeg * std::sqrt(rng.uniform());
      const double roll = 20.0 * kDeg * (2.0 * rng.uniform() - 1.0);
      const Eigen::Matrix3d rotation =
          (Eigen::AngleAxisd(tilt, optics::Vec3(std::cos(axis_angle), std::sin(axis_angle), 0.0)) *
           Eigen::AngleAxisd(roll, optics::Vec3::UnitZ()))
              .toRotationMatrix();
      Pose camera_from_target = Pose::Identity();
      camera_from_target.linear() = rotation;
      camera_from_target.translation() = distance / dir->z() * *dir - rotation * centre_in_target;
      bool inside = true;
      for (const double x : {e[0], e[1]})
        for (const double y : {e[2], e[3]}) {
          const std::optional<optics::Vec2> px = camera.project(camera_from_target * optics::Vec3(x, y, 0.0));
          inside = inside && px && px->x() > 2.0 && px->y() > 2.0 && px->x() < camera.width - 3.0 &&
                   px->y() < camera.height - 3.0;
        }
      if (inside) {
        views.push_back(camera_from_target);
        break;
      }
    }
  }
  return views;
}

}  // namespace hmd::sim
