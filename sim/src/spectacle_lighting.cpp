#include "hmd/sim/spectacle_lighting.hpp"

#include <algorithm>
#include <cmath>

#include "hmd/core/check.hpp"
#include "hmd/sim/spectacles.hpp"

namespace hmd::sim {

optics::PathSolverOptions refracted_path_options() {
  optics::PathSolverOptions o;
  o.tolerance_mm = 1e-9;
  o.search_half_angle_rad = 0.2;
  o.search_rings = 4;
  return o;
}

std::optional<double> landing_area_per_sr(const optics::Chain& towards_target, const Vec3& source,
                                          const Vec3& emitted) {
  constexpr double h = 1e-5;
  Vec3 a, b;
  optics::orthonormal_basis(emitted, a, b);
  const auto land = [&](const Vec3& offset, Vec3& p) {
    const optics::ChainTrace t =
        optics::trace_chain(towards_target, optics::Ray{source, (emitted + offset).normalized()});
    if (t.status != optics::TraceStatus::kOk) return false;
    p = t.ray.origin;
    return true;
  };
  Vec3 pa, ma, pb, mb;
  if (!land(h * a, pa) || !land(-h * a, ma) || !land(h * b, pb) || !land(-h * b, mb)) return std::nullopt;
  return ((pa - ma) / (2 * h)).cross((pb - mb) / (2 * h)).norm();
}

SpectacleLighting::SpectacleLighting(const Scene& scene, const RenderGeometry& geometry)
    : geometry_(geometry) {
  const std::optional<SpectacleLens> lens = scene.spectacle_lens();
  HMD_CHECK(lens, "SpectacleLighting needs spectacles");
  out_ = spectacle_chain(*lens, false);
  in_ = spectacle_chain(*lens, true);
  for (const optics::ChainSurface& c : out_) out_primitives_.push_back(geometry.find(c.name));
  const Vec3& centre = scene.eye.center_in_hmd;
  Vec3 lo = centre - Vec3::Constant(scene.eye.eyeball_radius),
       hi = centre + Vec3::Constant(scene.eye.eyeball_radius);
  for (const Primitive& p : geometry.primitives()) {
    const auto* mesh = std::get_if<MeshShape>(&p.shape);
    const auto diffuse = [](FaceKind k) {
      return k == FaceKind::kDiffuse || k == FaceKind::kSkin || k == FaceKind::kWetDiffuse;
    };
    if (!mesh || !(diffuse(p.front.kind) || diffuse(p.back.kind))) continue;
    for (const Vec3& v : mesh->vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
  }
  lo = lo.cwiseMax(centre - Vec3::Constant(kReachMm));
  hi = hi.cwiseMin(centre + Vec3::Constant(kReachMm));
  origin_ = lo;
  size_t total = 1;
  for (int k = 0; k < 3; ++k) {
    count_[k] = static_cast<int>(std::ceil((hi[k] - lo[k]) / kSpacingMm)) + 2;
    total *= static_cast<size_t>(count_[k]);
  }
  nodes_.reserve(geometry.lights().size());
  for (size_t l = 0; l < geometry.lights().size(); ++l) nodes_.emplace_back(total);
}

std::optional<SpectacleLighting::Incoming> SpectacleLighting::exact(size_t light_index, const Vec3& x) const {
  const Light& light = geometry_.lights()[light_index];
  const optics::PathSolution s =
      optics::solve_specular_path(out_, x, light.position, light.position - x, refracted_path_options());
  if (s.status != optics::PathStatus::kConverged) return std::nullopt;
  std::vector<optics::TraceEvent> events;
  const Vec3 w = s.direction.normalized();
  if (optics::trace_chain(out_, optics::Ray{x, w}, &events).status != optics::TraceStatus::kOk)
    return std::nullopt;
  const Vec3 emitted = (events.back().point - light.position).normalized();
  Incoming in;
  in.direction = w;
  const double intensity = light.profile.intensity(emitted.dot(light.axis));
  if (intensity <= 0.0) return in;
  double transmittance = 1.0;
  for (size_t k = 0; k < out_.size(); ++k)
    transmittance *= 1.0 - interface_reflectance(geometry_.primitives()[out_primitives_[k]],
                                                 events[k].cos_incidence, out_[k].n_before, out_[k].n_after);
  // The plane through x across w ends the chain from the LED.
  optics::Chain from_led = in_;
  optics::ChainSurface plane;
  plane.name = "across_the_path";
  Vec3 a, b;
  optics::orthonormal_basis(w, a, b);
  plane.frame_from_surface.linear() << a, b, w;
  plane.frame_from_surface.translation() = x;
  from_led.push_back(plane);
  const std::optional<double> area = landing_area_per_sr(from_led, light.position, emitted);
  if (!area || !(*area > 0.0)) return std::nullopt;
  in.irradiance = intensity * transmittance / *area;
  return in;
}

std::optional<SpectacleLighting::Incoming> SpectacleLighting::at(size_t light, const Vec3& x) const {
  const Vec3 g = (x - origin_) / kSpacingMm;
  int i[3];
  double f[3];
  for (int k = 0; k < 3; ++k) {
    if (!(g[k] >= 0.0 && g[k] < count_[k] - 1)) return std::nullopt;
    i[k] = static_cast<int>(g[k]);
    f[k] = g[k] - i[k];
  }
  Incoming sum;
  sum.direction = Vec3::Zero();
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = c >> 2;
    const size_t index = (static_cast<size_t>(i[2] + dz) * count_[1] + (i[1] + dy)) * count_[0] +
                         static_cast<size_t>(i[0] + dx);
    const Node& node = nodes_[light].get(index, [&](size_t) {
      Node n;
      const Vec3 p = origin_ + kSpacingMm * Vec3(i[0] + dx, i[1] + dy, i[2] + dz);
      if (const std::optional<Incoming> in = exact(light, p)) {
        n.valid = true;
        n.in = *in;
      }
      return n;
    });
    if (!node.valid) return std::nullopt;
    const double weight = (dx ? f[0] : 1.0 - f[0]) * (dy ? f[1] : 1.0 - f[1]) * (dz ? f[2] : 1.0 - f[2]);
    sum.irradiance += weight * node.in.irradiance;
    sum.direction += weight * node.in.direction;
  }
  sum.direction.normalize();
  return sum;
}

}  // namespace hmd::sim
