#include "hmd/sim/ior_bench.hpp"

#include <cmath>

#include <tbb/parallel_for.h>

#include "hmd/core/error.hpp"

namespace hmd::sim {

std::string IorBench::validate() const {
  if (!(camera_distance > 0.0)) return "the camera distance must be > 0";
  if (!(pattern_distance > 0.0)) return "the pattern distance must be > 0";
  if (ring_radii.empty()) return "the pattern needs at least one ring edge";
  for (size_t i = 0; i < ring_radii.size(); ++i)
    if (!(ring_radii[i] > (i == 0 ? 0.0 : ring_radii[i - 1])))
      return "ring radii must be positive and increasing";
  return camera.validate();
}

optics::Chain bench_lens(const optics::System& lens, double wavelength_nm, std::optional<double> ior) {
  optics::Chain chain = lens.chain(wavelength_nm);
  if (ior) {
    // The glass lies between the first and the last surface.
    for (size_t i = 0; i + 1 < chain.size(); ++i) chain[i].n_after = *ior;
    for (size_t i = 1; i < chain.size(); ++i) chain[i].n_before = *ior;
  }
  return chain;
}

std::optional<optics::Vec2> bench_pattern_point(const IorBench& bench, const optics::System& lens,
                                                const optics::Chain& chain, const optics::Vec2& pixel) {
  const std::optional<optics::Vec3> d = bench.camera.unproject(pixel);
  if (!d) return std::nullopt;
  // The camera frame is the lens frame shifted: +x, +y as the lens's, looking along +z.
  const optics::Ray ray{optics::Vec3(0.0, 0.0, -bench.camera_distance), *d};
  const optics::ChainTrace t = optics::trace_chain(chain, ray);
  if (t.status != optics::TraceStatus::kOk || !(t.ray.direction.z() > 0.0)) return std::nullopt;
  const double plane_z = lens.vertex_z(lens.surfaces.size() - 1) + bench.pattern_distance;
  const optics::Vec3 hit = t.ray.at((plane_z - t.ray.origin.z()) / t.ray.direction.z());
  return optics::Vec2(hit.x(), hit.y());
}

SensorImage capture_ior_view(const IorBench& bench, const optics::System& lens, const optics::Chain& chain,
                             const Sensor& sensor, double wavelength_nm, std::uint64_t seed) {
  if (const std::string why = bench.validate(); !why.empty()) throw InputError("IOR bench: " + why);
  const optics::Camera& cam = bench.camera;
  constexpr int n = 4;
  constexpr double kBlack = 0.05, kWhite = 0.85;
  const double white_radiance =
      0.75 * sensor.full_well_e / sensor.gain / electrons_per_radiance(sensor, wavelength_nm);
  const auto reflectance = [&](double r) {
    size_t edges_inside = 0;  // edges at smaller radius than r
    while (edges_inside < bench.ring_radii.size() && bench.ring_radii[edges_inside] < r) ++edges_inside;
    return edges_inside % 2 == 0 ? kBlack : kWhite;
  };
  std::vector<float> radiance(static_cast<size_t>(cam.width) * cam.height, 0.0f);
  tbb::parallel_for(0, cam.height, [&](int y) {
    for (int x = 0; x < cam.width; ++x) {
      double sum = 0.0;
      for (int sy = 0; sy < n; ++sy)
        for (int sx = 0; sx < n; ++sx)
          if (const std::optional<optics::Vec2> p = bench_pattern_point(
                  bench, lens, chain, optics::Vec2(x + (sx + 0.5) / n - 0.5, y + (sy + 0.5) / n - 0.5)))
            sum += reflectance(p->norm());
      radiance[static_cast<size_t>(y) * cam.width + x] =
          static_cast<float>(white_radiance * sum / (n * n) / kWhite);
    }
  });
  Scene scene;
  scene.camera.intrinsics = cam;
  scene.camera.sensor = sensor;
  scene.wavelength_nm = wavelength_nm;
  return expose(scene, radiance, seed);
}

}  // namespace hmd::sim
