#include "hmd/sim/iris_lighting.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include "hmd/optics/interaction.hpp"
#include "hmd/optics/specular_path.hpp"
#include "hmd/sim/spectacle_lighting.hpp"

namespace hmd::sim {

std::string IrisLightingOptions::validate() const {
  if (radial < 2 || radial > 4096) return "radial must lie within 2..4096";
  if (angular < 4 || angular > 4096) return "angular must lie within 4..4096";
  return {};
}

IrisLighting::IrisLighting(const Scene& scene, const RenderGeometry& geometry,
                           const IrisLightingOptions& options)
    : scene_(scene), geometry_(geometry), options_(options) {
  const int iris = geometry.find("eye_iris");
  const int anterior = geometry.find("eye_cornea_anterior");
  const int posterior = geometry.find("eye_cornea_posterior");
  const Primitive& iris_p = geometry.primitives()[iris];
  hmd_from_iris_ = iris_p.hmd_from_local;
  iris_from_hmd_ = hmd_from_iris_.inverse();
  const auto& annulus = std::get<optics::AnnularAperture>(std::get<SagShape>(iris_p.shape).surface.aperture);
  r0_ = annulus.inner_radius;
  r1_ = annulus.outer_radius;
  cornea_ = anterior;

  // The two corneal interfaces as chain surfaces, both ways, in the HMD frame.
  const auto surface = [&](int index, bool outwards) {
    const Primitive& p = geometry.primitives()[index];
    optics::ChainSurface c;
    c.name = p.name;
    c.surface = std::get<SagShape>(p.shape).surface;
    c.frame_from_surface = p.hmd_from_local;
    c.n_before = outwards ? p.n_front : p.n_back;  // the normal points into the eye
    c.n_after = outwards ? p.n_back : p.n_front;
    return c;
  };
  out_ = {surface(posterior, true), surface(anterior, true)};
  out_primitives_ = {posterior, anterior};
  optics::ChainSurface plane;
  plane.name = "iris_plane";
  plane.frame_from_surface = hmd_from_iris_;
  plane.n_before = plane.n_after = geometry.primitives()[posterior].n_front;
  in_ = {surface(anterior, false), surface(posterior, false), plane};
  if (const std::optional<SpectacleLens> glasses = scene.spectacle_lens()) {
    for (const optics::ChainSurface& c : spectacle_chain(*glasses, false)) {
      out_.push_back(c);
      out_primitives_.push_back(geometry.find(c.name));
    }
    const optics::Chain towards_eye = spectacle_chain(*glasses, true);
    in_.insert(in_.begin(), towards_eye.begin(), towards_eye.end());
  }

  for (const Light& light : geometry.lights())
    pupil_.push_back(incident(hmd_from_iris_ * Vec3::Zero(), light));
  grid_.assign(static_cast<size_t>(options_.radial) * options_.angular, 0.0);
  // Ring by ring (each in order, so the grid is the same on any thread count): every light's path
  // to a node starts from its path to the node before, a few hundredths of a radian away.
  // (The straight line alone misses a solvable path for about one node and light in ten.)
  const size_t lights = geometry.lights().size();
  paths_.assign(grid_.size() * lights, std::nullopt);
  tbb::parallel_for(0, options_.radial, [&](int i) {
    const double r = node_radius(i);
    for (int j = 0; j < options_.angular; ++j) {
      const double phi = 2.0 * std::numbers::pi * j / options_.angular;
      const Vec3 x = hmd_from_iris_ * Vec3(r * std::cos(phi), r * std::sin(phi), 0.0);
      const size_t node = static_cast<size_t>(i) * options_.angular + j;
      double total = 0.0;
      for (size_t l = 0; l < lights; ++l) {
        const std::optional<Vec3>& previous = j > 0 ? paths_[(node - 1) * lights + l] : std::nullopt;
        const Incident in = incident(x, geometry.lights()[l], previous ? &*previous : nullptr);
        total += in.irradiance;
        paths_[node * lights + l] = in.path;
      }
      grid_[node] = total;
    }
  });
}

double IrisLighting::node_radius(int i) const {
  return r0_ + (r1_ - r0_) * (i + 0.5) / options_.radial;
}

double IrisLighting::irradiance_exact(const Vec3& x) const {
  // Each light's path solved from its path to the nearest grid node.
  const auto [rho, phi] = polar(x);
  const int i =
      std::clamp(static_cast<int>(std::lround(rho * options_.radial - 0.5)), 0, options_.radial - 1);
  const int j =
      static_cast<int>(std::lround(phi / (2.0 * std::numbers::pi) * options_.angular)) % options_.angular;
  const size_t lights = geometry_.lights().size();
  const size_t node = static_cast<size_t>(i) * options_.angular + j;
  double total = 0.0;
  for (size_t l = 0; l < lights; ++l) {
    const std::optional<Vec3>& guess = paths_[node * lights + l];
    total += incident(x, geometry_.lights()[l], guess ? &*guess : nullptr).irradiance;
  }
  return total;
}

IrisLighting::Incident IrisLighting::incident(const Vec3& x, const Light& light, const Vec3* guess) const {
  const optics::PathSolverOptions solver = refracted_path_options();
  optics::PathSolution s;
  if (guess) s = optics::solve_specular_path(out_, x, light.position, *guess, solver);
  if (s.status != optics::PathStatus::kConverged)  // the straight line's start, as without a guess
    s = optics::solve_specular_path(out_, x, light.position, light.position - x, solver);
  if (s.status != optics::PathStatus::kConverged) return {};
  Incident none;
  none.path = s.direction;
  std::vector<optics::TraceEvent> events;
  optics::trace_chain(out_, optics::Ray{x, s.direction}, &events);
  const Vec3 exit = events.back().point;
  const Vec3 emitted = (exit - light.position).normalized();
  const double intensity = light.profile.intensity(emitted.dot(light.axis));
  if (intensity <= 0.0) return none;
  double transmittance = 1.0;
  for (size_t k = 0; k < out_.size(); ++k) {
    const Primitive& p = geometry_.primitives()[out_primitives_[k]];
    const double cos_i = events[k].cos_incidence, n1 = out_[k].n_before, n2 = out_[k].n_after;
    transmittance *=
        p.film ? 1.0 - interface_reflectance(p, cos_i, n1, n2) : optics::fresnel(cos_i, n1, n2).T();
  }
  // The air gaps: cornea → spectacles (when worn) and the last surface → LED.
  if (out_.size() > 2 && geometry_.occluded(events[1].point, cornea_, events[2].point, out_primitives_[2]))
    return none;
  if (geometry_.occluded(exit, out_primitives_.back(), light.position, light.primitive)) return none;
  // dA/dω: where rays leaving the LED round `emitted` land on the iris plane.
  const std::optional<double> area_per_sr = landing_area_per_sr(in_, light.position, emitted);
  if (!area_per_sr || !(*area_per_sr > 0.0)) return none;
  return {intensity * transmittance / *area_per_sr, s.direction, s.direction};
}

double IrisLighting::retro_radiance(const Vec3& towards_cornea, double reflectance, double lobe) const {
  double l = 0.0;
  for (const Incident& in : pupil_) {
    if (in.irradiance <= 0.0) continue;
    const double c = std::clamp(towards_cornea.dot(in.direction), -1.0, 1.0);
    const double angle = std::acos(c);
    l += reflectance * in.irradiance * std::exp(-0.5 * angle * angle / (lobe * lobe)) /
         (2.0 * std::numbers::pi * lobe * lobe);
  }
  return l;
}

double IrisLighting::irradiance_straight(const Vec3& x) const {
  const Vec3 normal = -hmd_from_iris_.linear().col(2);  // the iris faces the cornea (system −z)
  double total = 0.0;
  for (const Light& light : geometry_.lights()) {
    const Vec3 v = light.position - x;
    const double d = v.norm();
    const Vec3 w = v / d;
    const double cos_iris = w.dot(normal);
    const double intensity = light.profile.intensity(-w.dot(light.axis));
    if (cos_iris <= 0.0 || intensity <= 0.0) continue;
    // Fresnel at the two crossings of the straight segment, if it crosses both.
    double transmittance = 1.0;
    bool through = true;
    for (const optics::ChainSurface& c : out_) {
      const optics::Ray local = optics::transform(c.frame_from_surface.inverse(), optics::Ray{x, w});
      const optics::HitResult hit = optics::intersect(c.surface, local);
      if (hit.status != optics::HitStatus::kHit) {
        through = false;
        break;
      }
      transmittance *=
          optics::fresnel(std::abs(local.direction.dot(hit.hit.normal)), c.n_before, c.n_after).T();
    }
    if (!through) continue;
    total += intensity * transmittance * cos_iris / (d * d);
  }
  return total;
}

std::pair<double, double> IrisLighting::polar(const Vec3& point_in_hmd) const {
  const Vec3 p = iris_from_hmd_ * point_in_hmd;
  double phi = std::atan2(p.y(), p.x());
  if (phi < 0.0) phi += 2.0 * std::numbers::pi;
  return {(std::hypot(p.x(), p.y()) - r0_) / (r1_ - r0_), phi};
}

double IrisLighting::irradiance(const Vec3& point_in_hmd) const {
  const auto [rho, phi] = polar(point_in_hmd);
  const double u = std::clamp(rho * options_.radial - 0.5, 0.0, options_.radial - 1.0);
  const double v = phi / (2.0 * std::numbers::pi) * options_.angular;
  const int i = std::min(static_cast<int>(u), options_.radial - 2);
  const int j = static_cast<int>(v) % options_.angular;
  const int j1 = (j + 1) % options_.angular;
  const double fu = u - i, fv = v - std::floor(v);
  const auto g = [&](int a, int b) { return grid_[static_cast<size_t>(a) * options_.angular + b]; };
  return (1 - fu) * ((1 - fv) * g(i, j) + fv * g(i, j1)) + fu * ((1 - fv) * g(i + 1, j) + fv * g(i + 1, j1));
}

}  // namespace hmd::sim
