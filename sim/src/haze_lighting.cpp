#include "hmd/sim/haze_lighting.hpp"

#include <cmath>

#include "hmd/optics/interaction.hpp"

namespace hmd::sim {
namespace {

constexpr double kCellMm = 1.0;

}  // namespace

HazeLighting::HazeLighting(const Scene& scene, const RenderGeometry& geometry)
    : geometry_(geometry) {
  const OpticsHaze& haze = scene.haze;
  if (!haze.on()) return;
  const auto add = [&](int k, double tis, int smears, double radius, double half_width, double half_height,
                       std::uint64_t stream) {
    const Pose& hmd_from_local = geometry.primitives()[k].hmd_from_local;
    Face& f = faces_.emplace_back();
    f.primitive = k;
    f.layer = HazeLayer(tis, smears, radius, half_width, half_height, hmd_from_local, haze.seed, stream);
    f.local_from_hmd = hmd_from_local.inverse();
    f.half = std::max(radius, std::max(half_width, half_height));
    f.side = geometry.lights().size() <= 64 ? static_cast<int>(std::ceil(2.0 * f.half / kCellMm)) + 1 : 0;
    f.nodes = core::LazyArray<Node>(static_cast<size_t>(f.side) * f.side);
  };
  const auto count = [&](int most) { return static_cast<int>(std::lround(haze.smears * most)); };
  const std::vector<optics::SystemSurface>& lens = scene.lens.optics.surfaces;
  for (size_t i = 0; i < lens.size() && geometry.lens_eye_side() >= 0; ++i) {
    const int smears = i == 0 ? count(6) : 0;
    if (haze.lens > 0.0 || smears > 0)
      add(geometry.lens_eye_side() + static_cast<int>(i), haze.lens, smears,
          optics::aperture_outer_radius(lens[i].surface.aperture), 0.0, 0.0, 0x4A2E);
  }
  if (geometry.mirror_front() >= 0 && (haze.hot_mirror > 0.0 || count(4) > 0))
    add(geometry.mirror_front(), haze.hot_mirror, count(4), 0.0, 0.5 * scene.mirror.width,
        0.5 * scene.mirror.height, 0x4A2F);
  // The anterior cornea as a convex mirror of its vertex radius, and each light's image in it.
  const optics::Chain eye = scene.eye.optics.chain(scene.wavelength_nm);
  cornea_ = geometry.find("eye_" + eye[0].name);
  if (cornea_ < 0) return;
  n_cornea_ = eye[0].n_after;
  const Primitive& cornea = geometry.primitives()[cornea_];
  cornea_from_hmd_ = cornea.hmd_from_local.inverse();
  radius_ = 1.0 / optics::vertex_curvature(std::get<SagShape>(cornea.shape).surface.shape);
  centre_ = cornea.hmd_from_local * Vec3(0.0, 0.0, radius_);
  for (const Light& light : geometry.lights()) {
    const Vec3 a = (light.position - centre_).normalized();
    const double u = (light.position - centre_).norm() - radius_;
    images_.push_back(centre_ + (radius_ - u * 0.5 * radius_ / (u + 0.5 * radius_)) * a);
  }
}

const HazeLighting::Face* HazeLighting::face(int primitive) const {
  for (const Face& f : faces_)
    if (f.primitive == primitive) return &f;
  return nullptr;
}

double HazeLighting::tis(const Hit& hit) const {
  const Face* f = face(hit.primitive);
  return f ? f->layer.at(hit.point) : 0.0;
}

bool HazeLighting::direct(int i, const Vec3& point, Path& path) const {
  const Light& light = geometry_.lights()[i];
  const Vec3 v = light.position - point;
  const double d2 = v.squaredNorm();
  path.direction = v / std::sqrt(d2);
  const double intensity = light.profile.intensity(-path.direction.dot(light.axis));
  path.irradiance = intensity / d2;
  path.via = light.position;
  path.corneal = false;
  return intensity > 0.0;
}

bool HazeLighting::corneal(int i, const Vec3& point, Path& path) const {
  if (cornea_ < 0) return false;
  const Light& light = geometry_.lights()[i];
  path.direction = (images_[i] - point).normalized();
  // Where the line to the image meets the corneal sphere (from outside), on the clear cornea.
  const Vec3 oc = point - centre_;
  const double b = path.direction.dot(oc), c = oc.squaredNorm() - radius_ * radius_;
  if (c <= 0.0 || b * b - c < 0.0) return false;
  const double t = -b - std::sqrt(b * b - c);
  if (t <= 0.0) return false;
  const Vec3 x = point + t * path.direction;
  const Primitive& cornea = geometry_.primitives()[cornea_];
  const Vec3 local = cornea_from_hmd_ * x;
  if (local.z() >= radius_ ||
      !optics::inside_aperture(std::get<SagShape>(cornea.shape).surface.aperture, local.x(), local.y()))
    return false;
  const Vec3 to_light = light.position - x;
  const double u = to_light.norm(), cos_i = (x - centre_).dot(to_light) / (radius_ * u);
  if (cos_i <= 0.0) return false;
  const double intensity = light.profile.intensity(-to_light.dot(light.axis) / u);
  if (intensity <= 0.0) return false;
  // A convex mirror of focal length R/2 images a point u in front of it v = u·(R/2)/(u + R/2)
  // behind, and its intensity scales by (v/u)².
  const double m = 0.5 * radius_ / (u + 0.5 * radius_), v = u * m;
  path.irradiance = optics::fresnel(cos_i, 1.0, n_cornea_).R() * intensity * m * m / ((t + v) * (t + v));
  path.via = x;
  path.corneal = true;
  return true;
}

bool HazeLighting::blocked(const Vec3& point, int primitive, int i, const Path& path,
                           std::uint64_t& shadow_rays) const {
  const Light& light = geometry_.lights()[i];
  if (!path.corneal) {
    ++shadow_rays;
    return geometry_.occluded(point, primitive, light.position, light.primitive);
  }
  shadow_rays += 2;
  return geometry_.occluded(point, primitive, path.via, cornea_) ||
         geometry_.occluded(path.via, cornea_, light.position, light.primitive);
}

const HazeLighting::Node& HazeLighting::node(const Face& f, int row, int column) const {
  return f.nodes.get(static_cast<size_t>(row) * f.side + column, [&](size_t) {
    const Primitive& p = geometry_.primitives()[f.primitive];
    const double x = column * kCellMm - f.half, y = row * kCellMm - f.half;
    const double z = optics::sag(std::get<SagShape>(p.shape).surface.shape, x * x + y * y);
    Node n;
    if (!std::isfinite(z)) return n;
    n.known = true;
    const Vec3 at = p.hmd_from_local * Vec3(x, y, z);
    std::uint64_t unused = 0;
    for (size_t i = 0; i < geometry_.lights().size(); ++i) {
      const int k = static_cast<int>(i);
      Path path;
      if (direct(k, at, path) && !blocked(at, f.primitive, k, path, unused))
        n.direct |= std::uint64_t{1} << i;
      if (corneal(k, at, path) && !blocked(at, f.primitive, k, path, unused))
        n.corneal |= std::uint64_t{1} << i;
    }
    return n;
  });
}

bool HazeLighting::cell(const Face& f, const Vec3& point, Node& all, Node& any) const {
  if (f.side == 0) return false;
  const Vec3 q = f.local_from_hmd * point;
  const int c = static_cast<int>(std::floor((q.x() + f.half) / kCellMm)),
            r = static_cast<int>(std::floor((q.y() + f.half) / kCellMm));
  if (c < 0 || r < 0 || c + 1 >= f.side || r + 1 >= f.side) return false;
  all.direct = all.corneal = ~std::uint64_t{0};
  for (int corner = 0; corner < 4; ++corner) {
    const Node& n = node(f, r + corner / 2, c + corner % 2);
    if (!n.known) return false;
    all.direct &= n.direct;
    all.corneal &= n.corneal;
    any.direct |= n.direct;
    any.corneal |= n.corneal;
  }
  return true;
}

double HazeLighting::glare(const Hit& hit, const Vec3& facing, double r, const Vec3& reflected, double t,
                           const std::optional<Vec3>& refracted, std::uint64_t& shadow_rays) const {
  const Face* f = face(hit.primitive);
  Node all, any;
  const bool cached = f && cell(*f, hit.point, all, any);
  double sum = 0.0;
  for (size_t i = 0; i < geometry_.lights().size(); ++i) {
    const int k = static_cast<int>(i);
    const std::uint64_t bit = std::uint64_t{1} << (i % 64);
    for (const bool by_cornea : {false, true}) {
      const std::uint64_t seen_by_all = by_cornea ? all.corneal : all.direct;
      if (cached && !((by_cornea ? any.corneal : any.direct) & bit)) continue;
      Path path;
      if (!(by_cornea ? corneal(k, hit.point, path) : direct(k, hit.point, path))) continue;
      const bool reflecting = path.direction.dot(facing) > 0.0;
      const double share = reflecting ? r : t;
      if (!(share > 0.0) || (!reflecting && !refracted)) continue;
      if (!(cached && (seen_by_all & bit)) && blocked(hit.point, hit.primitive, k, path, shadow_rays))
        continue;
      sum +=
          share *
          optics::henyey_greenstein(path.direction.dot(reflecting ? reflected : *refracted), kHazeAsymmetry) *
          path.irradiance;
    }
  }
  return sum;
}

}  // namespace hmd::sim
