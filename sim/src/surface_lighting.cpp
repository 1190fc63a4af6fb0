#include "hmd/sim/surface_lighting.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include "hmd/core/random.hpp"
#include "hmd/sim/skin_texture.hpp"

namespace hmd::sim {

double direct_irradiance(const Scene& scene, const RenderGeometry& geometry, const Hit& hit,
                         const Vec3& normal, std::uint64_t& shadow_rays, const SpectacleLighting* spectacles,
                         std::uint64_t* visibility, Vec3* vector) {
  // The hash marks the light paths that face the point but are cut off (blocked, or off the
  // mirror's aperture): where that set changes the irradiance jumps; where a light merely sets below
  // the point's horizon it falls smoothly to zero.
  std::uint64_t cut = 0;
  const bool has_mirror = geometry.mirror_front() >= 0;
  const Primitive& mirror = geometry.primitives()[has_mirror ? geometry.mirror_front() : 0];
  double e = 0.0;
  Vec3 flux = Vec3::Zero();
  const Vec3 mn = mirror.hmd_from_local.linear().col(2), mo = mirror.hmd_from_local.translation();
  const double h = (hit.point - mo).dot(mn);
  for (size_t i = 0; i < geometry.lights().size(); ++i) {
    const Light& light = geometry.lights()[i];
    const Vec3 v = light.position - hit.point;
    const double d2 = v.squaredNorm();
    const Vec3 w = v / std::sqrt(d2);
    const double cos_s = w.dot(normal);
    const double intensity = light.profile.intensity(-w.dot(light.axis));
    if (cos_s > 0.0 && intensity > 0.0) {
      ++shadow_rays;
      int crossings = 0;
      const double pass =
          geometry.transmission(hit.point, hit.primitive, light.position, light.primitive, &crossings);
      std::optional<SpectacleLighting::Incoming> refracted;
      if (pass > 0.0 && crossings > 0 && spectacles) refracted = spectacles->at(i, hit.point);
      if (pass == 0.0) {
        cut ^= core::mix64(2 * i);
      } else if (refracted) {
        e += refracted->irradiance * std::max(0.0, refracted->direction.dot(normal));
        flux += refracted->irradiance * refracted->direction;
      } else {  // no spectacles, or their rim: the straight segment's light
        e += pass * intensity * cos_s / d2;
        flux += (pass * intensity / d2) * w;
      }
    }
    const double hl = (light.position - mo).dot(mn);
    if (!has_mirror || h <= 0.0 || hl <= 0.0) continue;
    const Vec3 image = light.position - 2.0 * hl * mn;
    const Vec3 v2 = image - hit.point;
    const double d2m = v2.squaredNorm();
    const Vec3 w2 = v2 / std::sqrt(d2m);
    const double cos_m = -w2.dot(mn), cos_s2 = w2.dot(normal);
    if (cos_m <= 0.0 || cos_s2 <= 0.0) continue;
    const Vec3 m = hit.point + (h / cos_m) * w2;
    const Vec3 m_local = mirror.hmd_from_local.inverse() * m;
    const optics::Surface& face = std::get<SagShape>(mirror.shape).surface;
    const double intensity2 = light.profile.intensity((m - light.position).normalized().dot(light.axis));
    if (intensity2 <= 0.0) continue;
    if (!optics::inside_aperture(face.aperture, m_local.x(), m_local.y())) {
      cut ^= core::mix64(2 * i + 1);
      continue;
    }
    const double r = mirror.coating->reflectance(scene.wavelength_nm, std::acos(std::min(1.0, cos_m)));
    shadow_rays += 2;
    const double to_mirror = geometry.transmission(hit.point, hit.primitive, m, geometry.mirror_front());
    const double pass = to_mirror > 0.0 ? to_mirror * geometry.transmission(m, geometry.mirror_front(),
                                                                            light.position, light.primitive)
                                        : 0.0;
    if (pass == 0.0) {
      cut ^= core::mix64(2 * i + 1);
      continue;
    }
    e += pass * intensity2 * r * cos_s2 / d2m;
    flux += (pass * intensity2 * r / d2m) * w2;
  }
  if (visibility) *visibility = cut;
  if (vector) *vector = flux;
  return e;
}

std::string SurfaceLightingOptions::validate() const {
  if (sclera_polar < 2 || sclera_polar > 4096 || sclera_azimuthal < 4 || sclera_azimuthal > 4096)
    return "sclera_polar must lie within 2..4096 and sclera_azimuthal within 4..4096";
  return {};
}

SurfaceLighting::SurfaceLighting(const Scene& scene, const RenderGeometry& geometry,
                                 const SurfaceLightingOptions& options)
    : scene_(scene), geometry_(geometry), options_(options), orbit_from_hmd_(scene.eye.hmd_from_orbit().inverse()) {
  if (scene.spectacle_lens()) spectacles_.emplace(scene, geometry);
  const auto& prims = geometry.primitives();
  // Meshes: a node at every vertex on both faces, the normal the area-weighted mean of its faces'.
  front_.resize(prims.size());
  back_.resize(prims.size());
  bounce_front_.resize(prims.size());
  bounce_back_.resize(prims.size());
  normals_.resize(prims.size());
  bounce_rays_ = scene.eye.skin_bounce_rays;
  for (size_t k = 0; k < prims.size(); ++k) {
    const auto* mesh = std::get_if<MeshShape>(&prims[k].shape);
    if (!mesh) continue;
    std::vector<Vec3>& normals = normals_[k];
    normals.assign(mesh->vertices.size(), Vec3::Zero());
    for (const auto& t : mesh->triangles) {
      const Vec3 n =
          (mesh->vertices[t[1]] - mesh->vertices[t[0]]).cross(mesh->vertices[t[2]] - mesh->vertices[t[0]]);
      for (int v : t) normals[v] += n;
    }
    for (Vec3& n : normals)
      if (n.norm() > 0.0) n.normalize();
    front_[k] = core::LazyArray<Node>(mesh->vertices.size());
    back_[k] = core::LazyArray<Node>(mesh->vertices.size());
    // The bounce: onto the skin's meshes and the wet tissue at the lids (tear menisci, caruncle,
    // plica); not the lashes or extra meshes.
    const Face& face = prims[k].front;
    if (bounce_rays_ > 0 && (face.kind == FaceKind::kSkin ||
                             (face.kind == FaceKind::kWetDiffuse && face.mask != MaskClass::kLashes))) {
      bounce_front_[k] = core::LazyArray<double>(mesh->vertices.size());
      bounce_back_[k] = core::LazyArray<double>(mesh->vertices.size());
    }
  }
  // The sclera: a grid over polar angle (from the limbus to 120° off the optical axis) and azimuth.
  sclera_ = geometry.find("eye_sclera");
  if (sclera_ >= 0) {
    const auto& ball = std::get<BallShape>(prims[sclera_].shape);
    eye_from_hmd_ = scene.eye.hmd_from_eye().inverse();
    theta0_ = std::acos(std::clamp(ball.z_max / ball.radius, -1.0, 1.0));
    theta1_ = std::max(theta0_ + 1e-3, 2.0 * std::numbers::pi / 3.0);
    sclera_grid_ = core::LazyArray<Node>(static_cast<size_t>(options_.sclera_polar) * options_.sclera_azimuthal);
  }
}

const SurfaceLighting::Node& SurfaceLighting::vertex_node(int k, int v, bool front) const {
  return (front ? front_ : back_)[k].get(v, [&](size_t i) {
    Node node;
    const Vec3& n = normals_[k][i];
    if (n.norm() == 0.0) return node;
    Hit h;
    h.primitive = k;
    h.point = std::get<MeshShape>(geometry_.primitives()[k].shape).vertices[i];
    std::uint64_t unused = 0;
    node.irradiance = direct_irradiance(scene_, geometry_, h, front ? n : Vec3(-n), unused, through(),
                                        &node.visibility, &node.vector);
    return node;
  });
}

const SurfaceLighting::Node& SurfaceLighting::sclera_node(int row, int column) const {
  const int rows = options_.sclera_polar, cols = options_.sclera_azimuthal;
  return sclera_grid_.get(static_cast<size_t>(row) * cols + column, [&](size_t) {
    const double theta = theta0_ + (theta1_ - theta0_) * row / (rows - 1);
    const double phi = 2.0 * std::numbers::pi * column / cols;
    const Vec3 n_eye(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
    const Pose hmd_from_eye = scene_.eye.hmd_from_eye();
    Hit h;
    h.primitive = sclera_;
    h.point = hmd_from_eye * (std::get<BallShape>(geometry_.primitives()[sclera_].shape).radius * n_eye);
    std::uint64_t unused = 0;
    Node node;
    node.irradiance = direct_irradiance(scene_, geometry_, h, hmd_from_eye.linear() * n_eye, unused,
                                        through(), &node.visibility);
    return node;
  });
}

Vec3 SurfaceLighting::shading_normal(const Hit& hit, bool front) const {
  const std::vector<Vec3>& normals = normals_[hit.primitive];
  if (normals.empty()) return front ? hit.normal : Vec3(-hit.normal);
  const auto& t = triangle(hit);
  const Vec3 n =
      ((1.0 - hit.u - hit.v) * normals[t[0]] + hit.u * normals[t[1]] + hit.v * normals[t[2]]).normalized();
  return front ? n : Vec3(-n);
}

const std::array<int, 3>& SurfaceLighting::triangle(const Hit& hit) const {
  return std::get<MeshShape>(geometry_.primitives()[hit.primitive].shape).triangles[hit.part];
}

bool SurfaceLighting::cached(const Hit& hit, bool front, bool agreeing, double& value) const {
  if (!(front ? front_ : back_)[hit.primitive].empty()) {
    const auto& t = triangle(hit);
    const int k = hit.primitive;
    const Node &a = vertex_node(k, t[0], front), &b = vertex_node(k, t[1], front), &c = vertex_node(k, t[2], front);
    if (agreeing && !(a.visibility == b.visibility && a.visibility == c.visibility)) return false;
    value = (1.0 - hit.u - hit.v) * a.irradiance + hit.u * b.irradiance + hit.v * c.irradiance;
    return true;
  }
  if (hit.primitive != sclera_ || !front) return false;
  const Vec3 p = eye_from_hmd_ * hit.point;
  const double theta = std::acos(std::clamp(p.z() / p.norm(), -1.0, 1.0));
  if (theta < theta0_ || theta > theta1_) return false;
  double phi = std::atan2(p.y(), p.x());
  if (phi < 0.0) phi += 2.0 * std::numbers::pi;
  const int rows = options_.sclera_polar, cols = options_.sclera_azimuthal;
  const double a = (theta - theta0_) / (theta1_ - theta0_) * (rows - 1);
  const double b = phi / (2.0 * std::numbers::pi) * cols;
  const int i = std::min(static_cast<int>(a), rows - 2);
  const int j = static_cast<int>(b) % cols, j1 = (j + 1) % cols;
  const double fa = a - i, fb = b - std::floor(b);
  const Node &n00 = sclera_node(i, j), &n01 = sclera_node(i, j1), &n10 = sclera_node(i + 1, j),
             &n11 = sclera_node(i + 1, j1);
  if (agreeing && !(n00.visibility == n01.visibility && n00.visibility == n10.visibility &&
                    n00.visibility == n11.visibility))
    return false;
  value = (1 - fa) * ((1 - fb) * n00.irradiance + fb * n01.irradiance) +
          fa * ((1 - fb) * n10.irradiance + fb * n11.irradiance);
  return true;
}

double SurfaceLighting::bounce(const Hit& hit, bool front) const {
  if ((front ? bounce_front_ : bounce_back_)[hit.primitive].empty()) return 0.0;
  const auto& t = triangle(hit);
  const int k = hit.primitive;
  return (1.0 - hit.u - hit.v) * vertex_bounce(k, t[0], front) + hit.u * vertex_bounce(k, t[1], front) +
         hit.v * vertex_bounce(k, t[2], front);
}

double SurfaceLighting::vertex_bounce(int k, int v, bool front) const {
  return (front ? bounce_front_ : bounce_back_)[k].get(v, [&](size_t) {
    // Cosine-weighted directions on a jittered √N × √N grid of the unit square, the jitter per vertex
    // and face (counter-based: the same whichever thread solves it); E = π · mean radiance seen.
    const auto& prims = geometry_.primitives();
    const int side = std::max(1, static_cast<int>(std::lround(std::sqrt(bounce_rays_))));
    const int count = side * side;
    const Vec3& nv = normals_[k][v];
    if (nv.norm() == 0.0) return 0.0;
    const Vec3 n = front ? nv : Vec3(-nv);
    const Vec3 e1 = (std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(n).normalized();
    const Vec3 e2 = n.cross(e1);
    core::Rng rng(0xB0C5, (static_cast<std::uint64_t>(k) << 40) ^ (static_cast<std::uint64_t>(v) << 1) ^
                              static_cast<std::uint64_t>(front ? 0 : 1));
    const Vec3& origin = std::get<MeshShape>(prims[k].shape).vertices[v];
    double sum = 0.0;
    for (int s = 0; s < count; ++s) {
      const double a = (s % side + rng.uniform()) / side, b = (s / side + rng.uniform()) / side;
      const double r = std::sqrt(a), phi = 2.0 * std::numbers::pi * b;
      const Vec3 w = r * std::cos(phi) * e1 + r * std::sin(phi) * e2 + std::sqrt(std::max(0.0, 1.0 - a)) * n;
      const std::optional<Hit> hit = geometry_.intersect(optics::Ray{origin, w}, k);
      if (!hit) continue;
      const Primitive& p = prims[hit->primitive];
      const bool seen_front = w.dot(hit->normal) < 0.0;
      const Face& f = seen_front ? p.front : p.back;
      if (f.kind != FaceKind::kDiffuse && f.kind != FaceKind::kSkin && f.kind != FaceKind::kWetDiffuse) continue;
      double e = 0.0;
      if (!cached(*hit, seen_front, false, e)) continue;
      const double albedo =
          f.kind == FaceKind::kSkin ? f.albedo * skin_albedo_factor(orbit_from_hmd_ * hit->point, scene_.eye.skin_texture)
                                    : f.albedo;
      sum += std::min(1.0, albedo) * e / std::numbers::pi;
    }
    return std::numbers::pi * sum / count;
  });
}

double SurfaceLighting::skin_irradiance(const Hit& hit, bool front, double& albedo_factor,
                                        std::uint64_t& shadow_rays) const {
  const SkinTexture& texture = scene_.eye.skin_texture;
  const Vec3 facing = front ? hit.normal : Vec3(-hit.normal);
  if (!texture.on()) {
    albedo_factor = 1.0;
    return irradiance(hit, front, facing, shadow_rays);
  }
  const Vec3 point = orbit_from_hmd_ * hit.point;
  albedo_factor = skin_albedo_factor(point, texture);
  if ((front ? front_ : back_)[hit.primitive].empty() || texture.relief == 0.0)
    return irradiance(hit, front, facing, shadow_rays);
  const Vec3 smooth = shading_normal(hit, front);
  const Vec3 bumped =
      orbit_from_hmd_.linear().transpose() * skin_bumped_normal(point, orbit_from_hmd_.linear() * smooth, texture);
  double e = 0.0;
  if (cached(hit, front, true, e)) {
    const auto& t = triangle(hit);
    const int k = hit.primitive;
    const Vec3 v = (1.0 - hit.u - hit.v) * vertex_node(k, t[0], front).vector +
                   hit.u * vertex_node(k, t[1], front).vector + hit.v * vertex_node(k, t[2], front).vector;
    return std::max(0.0, e + v.dot(bumped - smooth)) + bounce(hit, front);
  }
  return direct_irradiance(scene_, geometry_, hit, bumped, shadow_rays, through()) + bounce(hit, front);
}

double SurfaceLighting::irradiance(const Hit& hit, bool front, const Vec3& normal,
                                   std::uint64_t& shadow_rays) const {
  double e = 0.0;
  if (cached(hit, front, true, e)) return e + bounce(hit, front);
  if (!(front ? front_ : back_)[hit.primitive].empty())
    return direct_irradiance(scene_, geometry_, hit, shading_normal(hit, front), shadow_rays, through()) +
           bounce(hit, front);
  return direct_irradiance(scene_, geometry_, hit, normal, shadow_rays, through());
}

}  // namespace hmd::sim
