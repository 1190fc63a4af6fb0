#include "hmd/sim/render_geometry.hpp"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "hmd/core/error.hpp"
#include "hmd/optics/interaction.hpp"

namespace hmd::sim {
namespace {

using optics::Ray;

/// A ray leaving a primitive ignores that primitive's crossings closer than this (mm): far above the
/// solvers' 1e-11 mm residual, far below any feature of the scene.
constexpr double kSelfHitMm = 1e-6;
/// Tears: n 1.336 in the visible, ≈ 1.33 in the near-IR (water's dispersion; a 0.2 % difference in
/// the film's reflectance is left out).
constexpr double kTearIndex = 1.336;
/// Mascara's film: acrylate and wax polymers, n ≈ 1.5.
constexpr double kMascaraIndex = 1.5;

struct Box {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -Vec3::Constant(std::numeric_limits<double>::infinity());
  void add(const Vec3& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
};

/// A non-mesh primitive as Embree sees it: the cells of an n × n grid over its local (x, y) extent
/// that hold part of the surface, each an Embree primitive with the box of the surface above it, so
/// that the BVH's boxes hug the surface (a ray through a ring's hole, or past the edge of a plate,
/// meets none of them). Each crossing belongs to the one cell its (x, y) falls in, so every crossing
/// is reported once, by a cell whose box holds it.
struct Tiling {
  double x0 = 0.0, y0 = 0.0, step_x = 1.0, step_y = 1.0;  ///< the grid's corner and cell size, mm
  int n = 1;
  std::vector<int> cells;  ///< per Embree primitive: its cell, row-major (i_y · n + i_x)
  std::vector<Box> boxes;  ///< per Embree primitive: its box in the local frame
  int cell_of(double x, double y) const {
    const int ix = std::clamp(static_cast<int>(std::floor((x - x0) / step_x)), 0, n - 1);
    const int iy = std::clamp(static_cast<int>(std::floor((y - y0) / step_y)), 0, n - 1);
    return iy * n + ix;
  }
};

/// Cells about this size (mm), at most kMaxCells a side: small enough that the holder's rings and
/// the mirror's plates have boxes close to their surfaces, few enough that the BVH stays small
/// (bench/render_bench: 2 % faster than 6 mm and 8 a side, and 3 mm and 16 a side no faster).
constexpr double kCellMm = 4.0;
constexpr int kMaxCells = 12;

/// The range of distances from the axis over the rectangle [x0, x1] × [y0, y1].
void radius_range(double x0, double x1, double y0, double y1, double& r_min, double& r_max) {
  const double nx = std::clamp(0.0, x0, x1), ny = std::clamp(0.0, y0, y1);
  r_min = std::hypot(nx, ny);
  r_max = std::hypot(std::max(std::abs(x0), std::abs(x1)), std::max(std::abs(y0), std::abs(y1)));
}

/// The sag's range over r_min ≤ r ≤ r_max, widened by its largest change between neighbouring
/// samples (a smooth profile cannot leave that band within one sample step) and 1e-3 mm; false when
/// the sag is undefined all over. An anamorphic quadric's sag at radius r lies between its two
/// principal meridians' (it grows with c_x x² + c_y y²): both are sampled.
bool sag_range(const optics::Shape& shape, double r_min, double r_max, double& z_lo, double& z_hi) {
  constexpr int kSamples = 256;
  z_lo = std::numeric_limits<double>::infinity();
  z_hi = -z_lo;
  const bool rotational = optics::is_rotational(shape);
  double step_change = 0.0;
  for (int meridian = 0; meridian < (rotational ? 1 : 2); ++meridian) {
    double previous = std::numeric_limits<double>::quiet_NaN();
    for (int i = 0; i <= kSamples; ++i) {
      const double r = r_min + (r_max - r_min) * i / kSamples;
      const double z = rotational ? optics::sag(shape, r * r)
                                  : optics::sag_at(shape, meridian == 0 ? r : 0.0, meridian == 0 ? 0.0 : r);
      if (!std::isfinite(z)) continue;
      z_lo = std::min(z_lo, z);
      z_hi = std::max(z_hi, z);
      if (std::isfinite(previous)) step_change = std::max(step_change, std::abs(z - previous));
      previous = z;
    }
  }
  if (!(z_lo <= z_hi)) return false;
  z_lo -= step_change + 1e-3;
  z_hi += step_change + 1e-3;
  return true;
}

Tiling tile(const PrimitiveShape& shape) {
  Tiling tiling;
  const auto whole = [&](const Box& box) {
    tiling.cells = {0};
    tiling.boxes = {box};
    return tiling;
  };
  double hx = 0.0, hy = 0.0;
  if (const auto* sag = std::get_if<SagShape>(&shape)) {
    if (const auto* rect = std::get_if<optics::RectangularAperture>(&sag->surface.aperture)) {
      hx = rect->half_width;
      hy = rect->half_height;
    } else {
      hx = hy = optics::aperture_outer_radius(sag->surface.aperture);
    }
  } else if (const auto* tube = std::get_if<TubeShape>(&shape)) {
    hx = hy = tube->radius;
  } else {
    Box box;
    const auto& ball = std::get<BallShape>(shape);  // meshes are Embree's own triangles
    box.add(Vec3::Constant(-ball.radius));
    box.add(Vec3(ball.radius, ball.radius, std::min(ball.radius, ball.z_max)));
    return whole(box);
  }
  if (!std::isfinite(hx) || !std::isfinite(hy)) throw std::logic_error("a primitive without an aperture");
  tiling.n = std::clamp(static_cast<int>(std::ceil(2.0 * std::max(hx, hy) / kCellMm)), 1, kMaxCells);
  tiling.x0 = -hx;
  tiling.y0 = -hy;
  tiling.step_x = 2.0 * hx / tiling.n;
  tiling.step_y = 2.0 * hy / tiling.n;
  for (int iy = 0; iy < tiling.n; ++iy)
    for (int ix = 0; ix < tiling.n; ++ix) {
      const double x0 = -hx + ix * tiling.step_x, x1 = x0 + tiling.step_x;
      const double y0 = -hy + iy * tiling.step_y, y1 = y0 + tiling.step_y;
      double r_min = 0.0, r_max = 0.0;
      radius_range(x0, x1, y0, y1, r_min, r_max);
      constexpr double kSlack = 1e-6;  // mm: a crossing rounded off its circle still finds its cell
      double z_lo = 0.0, z_hi = 0.0;
      if (const auto* tube = std::get_if<TubeShape>(&shape)) {
        if (r_min > tube->radius + kSlack || r_max < tube->radius - kSlack) continue;
        z_lo = tube->z_min;
        z_hi = tube->z_max;
      } else {
        const auto& sag = std::get<SagShape>(shape);
        const optics::Aperture& a = sag.surface.aperture;
        if (!std::holds_alternative<optics::RectangularAperture>(a)) {
          const double inner = std::holds_alternative<optics::AnnularAperture>(a)
                                   ? std::get<optics::AnnularAperture>(a).inner_radius
                                   : 0.0;
          if (r_min > hx + kSlack || r_max < inner - kSlack) continue;
          r_min = std::max(r_min, inner - kSlack);
          r_max = std::min(r_max, hx + kSlack);
        }
        if (!sag_range(sag.surface.shape, std::max(0.0, r_min), r_max, z_lo, z_hi)) continue;
      }
      Box box;
      box.add(Vec3(x0, y0, z_lo));
      box.add(Vec3(x1, y1, z_hi));
      tiling.cells.push_back(iy * tiling.n + ix);
      tiling.boxes.push_back(box);
    }
  return tiling;
}

/// Roots t0 ≤ t1 of |o_perp + t d_perp|² = r², computed from the closest approach (no cancellation
/// for far origins). `a` = |d_perp|².
int circle_roots(double od, double oo, double a, double r, double& t0, double& t1) {
  if (a < 1e-300) return 0;
  const double tc = -od / a;
  const double closest2 = oo - od * od / a;  // |o_perp + tc d_perp|²
  const double h2 = (r * r - closest2) / a;
  if (h2 < 0.0) return 0;
  const double h = std::sqrt(h2);
  t0 = tc - h;
  t1 = tc + h;
  return 2;
}

/// How far outside its triangle (in barycentric weight) a hit that Embree's float test found is
/// still taken: the float test is watertight, so a ray through an edge is always reported, but
/// possibly on the neighbour of the triangle the double test puts it in. Float rounding at 30 mm
/// is 2e-6 mm, 4e-5 of a lash's 0.05 mm half-width; the slack moves a hit by at most 1e-4 of its
/// triangle's size.
constexpr double kFloatSlack = 1e-4;

/// Möller–Trumbore in double (barycentric bounds widened by kFloatSlack); the normal is the
/// triangle's geometric normal (its winding's).
bool intersect_triangle(const MeshShape& mesh, int triangle, const Ray& ray, double t_min, double t_max,
                        Hit& out) {
  const auto& tri = mesh.triangles[triangle];
  const Vec3& a = mesh.vertices[tri[0]];
  const Vec3 e1 = mesh.vertices[tri[1]] - a, e2 = mesh.vertices[tri[2]] - a;
  const Vec3 p = ray.direction.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-300) return false;
  const double inv = 1.0 / det;
  const Vec3 s = ray.origin - a;
  const double u = s.dot(p) * inv;
  if (u < -kFloatSlack || u > 1.0 + kFloatSlack) return false;
  const Vec3 q = s.cross(e1);
  const double v = ray.direction.dot(q) * inv;
  if (v < -kFloatSlack || u + v > 1.0 + kFloatSlack) return false;
  const double hit = e2.dot(q) * inv;
  if (hit <= t_min || hit >= t_max) return false;
  out.t = hit;
  out.normal = e1.cross(e2).normalized();
  out.part = triangle;
  out.u = u;
  out.v = v;
  return true;
}

/// A primitive's crossings with a local-frame ray (t > t_min, nearest first; for sags only those
/// inside the aperture), point and normal (to the front) in the local frame. Not for meshes
/// (intersect_triangle tests them triangle by triangle). An asphere is searched up to t_max only.
struct Crossings {
  int count = 0;
  std::array<double, 2> t{};
  std::array<Vec3, 2> point, normal;
  void add(double at, const Vec3& p, const Vec3& n) {
    t[count] = at;
    point[count] = p;
    normal[count++] = n;
  }
};

Crossings crossings_local(const Primitive& p, const Ray& ray, double t_min, double t_max) {
  Crossings out;
  if (const auto* sag = std::get_if<SagShape>(&p.shape)) {
    const optics::SagBand* band = sag->band ? &*sag->band : nullptr;
    const optics::SurfaceCrossings c = optics::intersect_all(sag->surface, ray, t_min, band, t_max);
    for (int i = 0; i < c.count; ++i)
      if (c.hits[i].t > t_min && c.hits[i].in_aperture)
        out.add(c.hits[i].t, c.hits[i].point, c.hits[i].normal);
    return out;
  }
  double roots[2];
  if (const auto* ball = std::get_if<BallShape>(&p.shape)) {
    const Vec3& o = ray.origin;
    const Vec3& d = ray.direction;
    if (!circle_roots(o.dot(d), o.squaredNorm(), d.squaredNorm(), ball->radius, roots[0], roots[1]))
      return out;
    for (double r : roots) {
      const Vec3 q = ray.at(r);
      if (r > t_min && q.z() <= ball->z_max) out.add(r, q, q.normalized());
    }
    return out;
  }
  const auto& tube = std::get<TubeShape>(p.shape);
  const Eigen::Vector2d o = ray.origin.head<2>(), d = ray.direction.head<2>();
  if (!circle_roots(o.dot(d), o.squaredNorm(), d.squaredNorm(), tube.radius, roots[0], roots[1])) return out;
  for (double r : roots) {
    const Vec3 q = ray.at(r);
    if (r > t_min && q.z() >= tube.z_min && q.z() <= tube.z_max)
      out.add(r, q, Vec3(q.x(), q.y(), 0.0).normalized());
  }
  return out;
}

/// The query Embree hands to the callbacks: its context first, then the double ray and the result.
struct Query {
  RTCIntersectContext context;
  const std::vector<Primitive>* primitives = nullptr;
  const std::vector<Pose>* local_from_hmd = nullptr;
  Ray ray;
  int from = -1;
  int skip = -1;
  double t_best = 0.0;
  Hit hit;
  bool occluded = false;
  int solved = -1;  ///< the primitive whose crossings `crossings` holds: its cells share one solve
  Crossings crossings;
};

/// What each Embree geometry's user pointer points to.
struct Slot {
  int index = 0;
  Tiling tiling;           ///< non-meshes: one Embree primitive per cell
  std::vector<Box> boxes;  ///< per cell, HMD frame, padded
  const MeshShape* mesh = nullptr;  ///< meshes: Embree triangles, each hit tested again in double
};

Box pad(Box box) {
  const double margin = 1e-3 + 1e-6 * std::max(box.lo.cwiseAbs().maxCoeff(), box.hi.cwiseAbs().maxCoeff());
  box.lo -= Vec3::Constant(margin);
  box.hi += Vec3::Constant(margin);
  return box;
}

void bounds_callback(const RTCBoundsFunctionArguments* args) {
  const Slot* slot = static_cast<const Slot*>(args->geometryUserPtr);
  const Box* box = &slot->boxes[args->primID];
  RTCBounds* b = args->bounds_o;
  b->lower_x = static_cast<float>(box->lo.x());
  b->lower_y = static_cast<float>(box->lo.y());
  b->lower_z = static_cast<float>(box->lo.z());
  b->upper_x = static_cast<float>(box->hi.x());
  b->upper_y = static_cast<float>(box->hi.y());
  b->upper_z = static_cast<float>(box->hi.z());
}

/// Tests Embree primitive `part` of `slot` against the query's double ray; true when it hits closer
/// than t_best.
bool test_primitive(Query& q, const Slot& slot, unsigned part, Hit& hit) {
  const int index = slot.index;
  if (index == q.skip) return false;
  const Primitive& p = (*q.primitives)[index];
  hit.primitive = index;
  const double t_min = index == q.from ? kSelfHitMm : 0.0;
  if (q.solved != index) {  // t_best only shrinks: crossings solved up to an earlier one still hold
    q.crossings = crossings_local(p, optics::transform((*q.local_from_hmd)[index], q.ray), t_min, q.t_best);
    q.solved = index;
  }
  const Crossings& c = q.crossings;
  for (int i = 0; i < c.count; ++i) {
    if (c.t[i] >= q.t_best) return false;
    if (slot.tiling.cell_of(c.point[i].x(), c.point[i].y()) != slot.tiling.cells[part]) continue;
    hit.t = c.t[i];
    hit.normal = p.hmd_from_local.linear() * c.normal[i];
    return true;
  }
  return false;
}

float float_above(double t) {
  const float f = static_cast<float>(t);
  return static_cast<double>(f) >= t ? f : std::nextafter(f, std::numeric_limits<float>::infinity());
}

/// The shared start of both callbacks: the query and whether this primitive is hit closer.
template <class Arguments>
bool callback_hit(const Arguments* args, Query*& q, Hit& hit) {
  if (args->N != 1 || !args->valid[0]) return false;
  q = reinterpret_cast<Query*>(args->context);
  return test_primitive(*q, *static_cast<const Slot*>(args->geometryUserPtr), args->primID, hit);
}

/// A closer hit becomes the query's best.
void keep(Query& q, Hit hit) {
  q.t_best = hit.t;
  hit.point = q.ray.at(hit.t);
  q.hit = hit;
}

void intersect_callback(const RTCIntersectFunctionNArguments* args) {
  Query* q = nullptr;
  Hit hit;
  if (!callback_hit(args, q, hit)) return;
  keep(*q, hit);
  auto* rayhit = reinterpret_cast<RTCRayHit*>(args->rayhit);
  rayhit->ray.tfar = float_above(hit.t);
  rayhit->hit.geomID = args->geomID;
  rayhit->hit.primID = args->primID;
}

void occluded_callback(const RTCOccludedFunctionNArguments* args) {
  Query* q = nullptr;
  Hit hit;
  if (!callback_hit(args, q, hit)) return;
  q->occluded = true;
  reinterpret_cast<RTCRay*>(args->ray)->tfar = -std::numeric_limits<float>::infinity();
}

/// A hit Embree's float triangle test found on a mesh, tested again in double against the query
/// (vertices in the HMD frame); false rejects it.
bool mesh_hit(const RTCFilterFunctionNArguments* args, Query*& q, Hit& hit) {
  if (args->N != 1 || !args->valid[0]) return false;
  q = reinterpret_cast<Query*>(const_cast<RTCIntersectContext*>(args->context));
  const Slot& slot = *static_cast<const Slot*>(args->geometryUserPtr);
  if (slot.index == q->skip) return false;
  hit.primitive = slot.index;
  const double t_min = slot.index == q->from ? kSelfHitMm : 0.0;
  return intersect_triangle(*slot.mesh, static_cast<int>(RTCHitN_primID(args->hit, 1, 0)), q->ray, t_min,
                            q->t_best, hit);
}

void mesh_intersect_filter(const RTCFilterFunctionNArguments* args) {
  Query* q = nullptr;
  Hit hit;
  if (!mesh_hit(args, q, hit))
    args->valid[0] = 0;
  else
    keep(*q, hit);
}

void mesh_occluded_filter(const RTCFilterFunctionNArguments* args) {
  Query* q = nullptr;
  Hit hit;
  if (!mesh_hit(args, q, hit))
    args->valid[0] = 0;
  else
    q->occluded = true;
}

RTCRay embree_ray(const Ray& ray, double t_max) {
  RTCRay r{};
  r.org_x = static_cast<float>(ray.origin.x());
  r.org_y = static_cast<float>(ray.origin.y());
  r.org_z = static_cast<float>(ray.origin.z());
  r.dir_x = static_cast<float>(ray.direction.x());
  r.dir_y = static_cast<float>(ray.direction.y());
  r.dir_z = static_cast<float>(ray.direction.z());
  r.tnear = 0.0f;
  r.tfar = std::isfinite(t_max) ? float_above(t_max) : std::numeric_limits<float>::infinity();
  r.mask = 0xFFFFFFFFu;
  r.flags = 0;
  return r;
}

Pose translated(const Pose& frame, const Vec3& offset_in_frame) {
  Pose p = frame;
  p.translation() = frame * offset_in_frame;
  return p;
}

/// A pose whose local +z is `axis` (unit), placed at `origin`.
Pose pose_along(const Vec3& origin, const Vec3& axis) {
  Vec3 u, v;
  optics::orthonormal_basis(axis, u, v);
  Pose p = Pose::Identity();
  p.linear().col(0) = u;
  p.linear().col(1) = v;
  p.linear().col(2) = axis;
  p.translation() = origin;
  return p;
}

optics::Surface flat(const optics::Aperture& aperture) {
  return optics::Surface{optics::Plane{}, aperture};
}

Face diffuse(double albedo, MaskClass mask) {
  return Face{FaceKind::kDiffuse, albedo, mask};
}
Face black(MaskClass mask) {
  return Face{FaceKind::kAbsorber, 0.0, mask};
}
constexpr Face kGlass{FaceKind::kDielectric, 0.0, MaskClass::kBackground};

/// Each mask class's name and preview colour, in MaskClass order.
struct MaskClassInfo {
  const char* name;
  std::array<std::uint8_t, 3> rgb;
};
constexpr MaskClassInfo kMaskClassInfo[kMaskClassCount] = {{"background", {0, 0, 0}},
                                                           {"pupil", {230, 25, 75}},
                                                           {"iris", {60, 180, 75}},
                                                           {"sclera", {255, 225, 25}},
                                                           {"skin", {245, 130, 48}},
                                                           {"lens_holder", {0, 130, 200}},
                                                           {"reflective_ring", {240, 50, 230}},
                                                           {"led", {255, 255, 255}},
                                                           {"lashes", {145, 30, 180}},
                                                           {"dust", {150, 100, 50}},
                                                           {"spectacle_frame", {0, 128, 128}},
                                                           {"caruncle", {250, 160, 190}}};

const MaskClassInfo* info_of(MaskClass mask) {
  const int k = static_cast<int>(mask);
  return k >= 0 && k < kMaskClassCount ? &kMaskClassInfo[k] : nullptr;
}

}  // namespace

std::array<std::uint8_t, 3> mask_class_rgb(MaskClass mask) {
  const MaskClassInfo* i = info_of(mask);
  return i ? i->rgb : std::array<std::uint8_t, 3>{128, 128, 128};
}

const char* to_string(MaskClass mask) {
  const MaskClassInfo* i = info_of(mask);
  return i ? i->name : "?";
}

struct RenderGeometry::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  RTCScene shadow_scene = nullptr;  ///< the primitives that cast shadows
  std::vector<Pose> local_from_hmd;
  std::vector<Slot> slots;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (shadow_scene) rtcReleaseScene(shadow_scene);
    if (device) rtcReleaseDevice(device);
  }
};

void RenderGeometry::add(Primitive p) {
  primitives_.push_back(std::move(p));
}

void RenderGeometry::add_eye(const Scene& scene) {
  const double w = scene.wavelength_nm;
  const Eye& eye = scene.eye;
  // The eye: the clear cornea out to the limbus (iris_radius), opaque sclera on the corneal bulge
  // beyond it up to where the bulge meets the eyeball sphere, the posterior cornea, iris and pupil
  // in the stop plane, and the eyeball sphere (sclera outside, the dark interior inside).
  const Pose hmd_from_system = eye.hmd_from_eye() * eye.eye_from_system();
  const optics::Chain eye_chain = eye.optics.chain(w);
  const std::optional<double> junction = eye.sclera_junction_radius();
  if (!junction)
    throw InputError(scene.file + ": /eye/apex_distance_mm: the cornea does not meet the eyeball");
  const double limbus = eye.clear_cornea_radius(), root = eye.iris_root_radius();
  const double n_cornea = eye_chain[0].n_after;
  const int stop = eye.optics.stop_index();
  const double z_stop = eye.pupil_plane_z();
  for (int i = 0; i < 2; ++i) {
    const optics::ChainSurface& c = eye_chain[i];
    Primitive p;
    p.name = "eye_" + c.name;
    optics::Surface surface = c.surface;
    surface.aperture = optics::CircularAperture{i == 0 ? limbus : root};
    p.shape = SagShape{surface, std::nullopt};
    p.hmd_from_local = hmd_from_system * c.frame_from_surface;
    p.front = p.back = kGlass;
    p.n_front = c.n_after;  // the surface normal points along +z of the system: into the eye
    p.n_back = c.n_before;
    add(p);
  }
  if (*junction > limbus) {
    Primitive bulge;
    bulge.name = "eye_limbal_sclera";
    bulge.shape =
        SagShape{optics::Surface{eye_chain[0].surface.shape, optics::AnnularAperture{limbus, *junction}}, {}};
    bulge.hmd_from_local = hmd_from_system * eye_chain[0].frame_from_surface;
    bulge.back = Face{FaceKind::kWetDiffuse, eye.sclera_albedo, MaskClass::kSclera, n_cornea};  // outside the eye
    bulge.front = black(MaskClass::kIris);
    bulge.n_back = 1.0;
    bulge.n_front = n_cornea;
    add(bulge);
  }
  const Pose hmd_from_stop = hmd_from_system * eye_chain[stop].frame_from_surface;
  const double z_stop_in_eye = eye.apex_distance - z_stop;
  const double wall =
      std::sqrt(std::max(0.0, eye.eyeball_radius * eye.eyeball_radius - z_stop_in_eye * z_stop_in_eye));
  const double iris_outer = std::max(std::min(wall, root), eye.pupil_radius);
  {
    Primitive iris;
    iris.name = "eye_iris";
    iris.shape = SagShape{flat(optics::AnnularAperture{eye.pupil_radius, iris_outer}), {}};
    iris.hmd_from_local = hmd_from_stop;
    iris.back = Face{FaceKind::kIris, eye.iris_albedo, MaskClass::kIris};  // seen from the cornea
    iris.front = black(MaskClass::kIris);
    add(iris);
    if (wall > iris_outer) {
      // The iris root, from the posterior cornea's edge out to the eyeball wall: without it the
      // camera saw into the dark interior through that gap (a black crescent round the iris).
      // Approximation: it is shaded as the iris at its root (the MNEE grid's outer edge), since no
      // LED path through both corneal surfaces reaches it.
      Primitive ring = iris;
      ring.name = "eye_iris_root";
      ring.shape = SagShape{flat(optics::AnnularAperture{iris_outer, wall}), {}};
      add(ring);
    }
    Primitive pupil;
    pupil.name = "eye_pupil";
    pupil.shape = SagShape{flat(optics::CircularAperture{eye.pupil_radius}), {}};
    pupil.hmd_from_local = hmd_from_stop;
    pupil.front = Face{FaceKind::kPupil, 0.0, MaskClass::kPupil};  // from inside the eye
    pupil.back = Face{FaceKind::kPupil, eye.retina_retroreflectance, MaskClass::kPupil};
    add(pupil);
  }
  // Behind the pupil: the crystalline lens (Purkinje images III and IV) and the black retina.
  for (size_t i = static_cast<size_t>(stop) + 1; i < eye_chain.size(); ++i) {
    const optics::ChainSurface& c = eye_chain[i];
    Primitive p;
    p.name = "eye_" + c.name;
    p.shape = SagShape{c.surface, c.band};
    p.hmd_from_local = hmd_from_system * c.frame_from_surface;
    const bool last = i + 1 == eye_chain.size();
    p.front = p.back = last ? black(MaskClass::kPupil) : kGlass;
    p.n_front = c.n_after;
    p.n_back = c.n_before;
    add(p);
  }
  {
    Primitive ball;
    ball.name = "eye_sclera";
    const double z_limbus =
        eye.apex_distance - optics::sag(eye.optics.surfaces[0].surface.shape, *junction * *junction);
    ball.shape = BallShape{eye.eyeball_radius, z_limbus};
    ball.hmd_from_local = eye.hmd_from_eye();
    ball.front = Face{FaceKind::kWetDiffuse, eye.sclera_albedo, MaskClass::kSclera, n_cornea};
    ball.back = black(MaskClass::kIris);
    ball.n_front = 1.0;
    ball.n_back = n_cornea;  // the tear film's index, for the sclera's specular reflection
    add(ball);
  }
}

void RenderGeometry::add_skin(const Scene& scene) {
  const Eye& eye = scene.eye;
  // Eyelids and skin: fixed to the head (the eye's rest frame), both faces diffuse skin.
  for (const TriangleMesh& m : eye.eyelids) {
    Primitive p;
    p.name = "eyelids_" + m.name;
    MeshShape mesh;
    for (const Vec3& v : m.positions) mesh.vertices.push_back(eye.hmd_from_orbit() * v);
    mesh.triangles = m.triangles;
    p.shape = std::move(mesh);
    const bool lashes = m.material == "lashes";
    p.front = p.back = lashes ? diffuse(m.albedo, MaskClass::kLashes)
                              : Face{FaceKind::kSkin, m.albedo, MaskClass::kSkin};
    // Procedural lashes with mascara's gloss: its film (a polymer of index 1.5) on both faces.
    if (lashes && eye.lashes && eye.lashes->gloss > 0.0)
      p.front = p.back = Face{FaceKind::kWetDiffuse, m.albedo, MaskClass::kLashes, kMascaraIndex, eye.lashes->gloss};
    // The tear menisci: the lid margin's tissue under tears, a specular film everywhere.
    const bool meniscus = m.material == "tear_meniscus", plica = m.material == "plica";
    if (meniscus) p.front = p.back = Face{FaceKind::kWetDiffuse, m.albedo, MaskClass::kSkin, kTearIndex, 1.0};
    // The caruncle and plica: tissue under the tear film, their own mask class.
    if (plica || m.material == "caruncle")
      p.front = p.back = Face{FaceKind::kWetDiffuse, m.albedo, MaskClass::kCaruncle, kTearIndex, 1.0};
    // Thin sheets: their shadows would break the lighting caches' smoothness.
    p.casts_shadows = !lashes && !meniscus && !plica;
    add(p);
  }

  // Extra meshes from the scene, diffuse on both faces.
  for (const ExtraMesh& extra : scene.meshes) {
    Primitive p;
    p.name = "mesh_" + extra.mesh.name;
    p.shape = MeshShape{extra.mesh.positions, extra.mesh.triangles};
    const MaskClass mask = extra.mask_class == "skin"              ? MaskClass::kSkin
                           : extra.mask_class == "lens_holder"     ? MaskClass::kLensHolder
                           : extra.mask_class == "reflective_ring" ? MaskClass::kReflectiveRing
                                                                   : MaskClass::kBackground;
    p.front = p.back = diffuse(extra.mesh.albedo, mask);
    add(p);
  }
}

void RenderGeometry::add_lens_and_holder(const Scene& scene) {
  const double w = scene.wavelength_nm;
  // The lens and its holder.
  const optics::Chain lens = scene.lens.optics.chain(w);
  lens_eye_side_ = static_cast<int>(primitives_.size());
  for (const optics::ChainSurface& c : lens) {
    Primitive p;
    p.name = "lens_" + c.name;
    // Crossings outside the aperture are discarded here, so the asphere is searched within it only.
    std::optional<optics::SagBand> band;
    if (const auto* asphere = std::get_if<optics::EvenAsphere>(&c.surface.shape))
      band =
          optics::asphere_sag_band_within(*asphere, optics::aperture_outer_radius(c.surface.aperture) + 1e-3);
    p.shape = SagShape{c.surface, band};
    p.hmd_from_local = scene.lens.hmd_from_lens * c.frame_from_surface;
    p.front = p.back = kGlass;
    p.n_front = c.n_after;
    p.n_back = c.n_before;
    add(p);
  }
  const LensHolder& h = scene.holder;
  const Pose& hmd_from_lens = scene.lens.hmd_from_lens;
  {
    Primitive eye_face;
    eye_face.name = "holder_eye_face";
    eye_face.shape = SagShape{flat(optics::AnnularAperture{h.inner_radius, h.outer_radius}), {}};
    eye_face.hmd_from_local = translated(hmd_from_lens, Vec3(0, 0, h.eye_face_z));
    eye_face.back = diffuse(h.albedo, MaskClass::kLensHolder);  // lens frame −z: towards the eye
    eye_face.front = black(MaskClass::kLensHolder);
    add(eye_face);
    const double radii[4] = {h.inner_radius, h.ring_inner_radius, h.ring_outer_radius, h.outer_radius};
    for (int band = 0; band < 3; ++band) {
      if (radii[band + 1] <= radii[band]) continue;
      Primitive face;
      face.name = band == 1 ? "holder_reflective_ring" : "holder_display_face";
      face.shape = SagShape{flat(optics::AnnularAperture{radii[band], radii[band + 1]}), {}};
      face.hmd_from_local = translated(hmd_from_lens, Vec3(0, 0, h.display_face_z));
      face.front = band == 1 ? diffuse(h.ring_albedo, MaskClass::kReflectiveRing)
                             : diffuse(h.albedo, MaskClass::kLensHolder);
      face.back = black(MaskClass::kLensHolder);
      add(face);
    }
    for (const double radius : {h.inner_radius, h.outer_radius}) {
      Primitive tube;
      tube.name = radius == h.inner_radius ? "holder_inner_wall" : "holder_outer_wall";
      tube.shape = TubeShape{radius, h.eye_face_z, h.display_face_z};
      tube.hmd_from_local = hmd_from_lens;
      tube.front = tube.back = black(MaskClass::kLensHolder);
      add(tube);
    }
  }
}

void RenderGeometry::add_lights(const Scene& scene) {
  // LEDs: emitting discs, and the lights next-event estimation samples.
  const auto add_led = [&](const std::string& name, const Vec3& position, const Vec3& axis,
                           const LedProfile& profile, bool on) {
    Primitive disc;
    disc.name = name;
    disc.shape = SagShape{flat(optics::CircularAperture{profile.radius}), {}};
    disc.hmd_from_local = pose_along(position, axis);
    disc.front = on ? Face{FaceKind::kEmitter, 0.0, MaskClass::kLed} : black(MaskClass::kLed);
    disc.back = black(MaskClass::kLed);
    if (on) {
      disc.light = static_cast<int>(lights_.size());
      lights_.push_back(Light{name, position, axis, profile, static_cast<int>(primitives_.size())});
    }
    add(disc);
  };
  for (int i = 0; i < scene.leds.count; ++i)
    add_led("led_" + std::to_string(i), scene.leds.led_position_in_hmd(i), scene.leds.axis_in_hmd(),
            scene.leds.profile, scene.leds.on);
  for (size_t i = 0; i < scene.ring_lights.positions_in_hmd.size(); ++i) {
    const Vec3& p = scene.ring_lights.positions_in_hmd[i];
    add_led("ring_light_" + std::to_string(i), p, (scene.ring_lights.aim_in_hmd - p).normalized(),
            scene.ring_lights.profile, scene.ring_lights.on);
  }
}

void RenderGeometry::add_mirror_and_display(const Scene& scene) {
  const double w = scene.wavelength_nm;
  // The hot mirror: coated face (towards eye and camera), glass, uncoated back face.
  if (scene.mirror.present) {
    const double n_glass = scene.mirror.glass.index(w);
    const optics::Aperture rect =
        optics::RectangularAperture{0.5 * scene.mirror.width, 0.5 * scene.mirror.height};
    Primitive coated;
    coated.name = "hot_mirror_coated_face";
    coated.shape = SagShape{flat(rect), {}};
    coated.hmd_from_local = scene.mirror.hmd_from_mirror;
    coated.front = coated.back = Face{FaceKind::kHotMirror, 0.0, MaskClass::kBackground};
    coated.n_front = 1.0;
    coated.n_back = n_glass;
    coated.coating = &scene.mirror.coating;
    mirror_front_ = static_cast<int>(primitives_.size());
    add(coated);
    Primitive back;
    back.name = "hot_mirror_back_face";
    back.shape = SagShape{flat(rect), {}};
    back.hmd_from_local = translated(scene.mirror.hmd_from_mirror, Vec3(0, 0, -scene.mirror.thickness));
    back.front = back.back = kGlass;
    back.n_front = n_glass;
    back.n_back = 1.0;
    add(back);
  }
  {
    Primitive display;
    display.name = "display";
    display.shape = SagShape{
        flat(optics::RectangularAperture{0.5 * scene.display.width, 0.5 * scene.display.height}), {}};
    display.hmd_from_local = scene.display.hmd_from_display;
    display.front = Face{FaceKind::kDisplay, scene.display.albedo, MaskClass::kBackground};
    display.back = black(MaskClass::kBackground);
    add(display);
  }
}

void RenderGeometry::build_embree() {
  // Embree: one user geometry per primitive, with padded float bounds.
  Impl& im = *impl_;
  im.device = rtcNewDevice("verbose=0");
  if (!im.device) throw std::runtime_error("Embree: cannot create a device");
  im.scene = rtcNewScene(im.device);
  im.shadow_scene = rtcNewScene(im.device);
  for (RTCScene scene : {im.scene, im.shadow_scene}) rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  const size_t n = primitives_.size();
  im.local_from_hmd.resize(n);
  im.slots.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Primitive& p = primitives_[i];
    Slot& slot = im.slots[i];
    im.local_from_hmd[i] = p.hmd_from_local.inverse();
    slot.index = static_cast<int>(i);
    slot.mesh = std::get_if<MeshShape>(&p.shape);
    if (!slot.mesh) slot.tiling = tile(p.shape);
    for (const Box& local : slot.tiling.boxes) {
      Box world;
      for (int corner = 0; corner < 8; ++corner)
        world.add(p.hmd_from_local * Vec3(corner & 1 ? local.hi.x() : local.lo.x(),
                                          corner & 2 ? local.hi.y() : local.lo.y(),
                                          corner & 4 ? local.hi.z() : local.lo.z()));
      slot.boxes.push_back(pad(world));
    }
    // Shadow rays see only the primitives that cast shadows (they pass the lashes).
    for (RTCScene scene : {im.scene, im.shadow_scene}) {
      if (scene == im.shadow_scene && !p.casts_shadows) continue;
      RTCGeometry g = nullptr;
      if (slot.mesh) {
        g = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_TRIANGLE);
        const std::vector<Vec3>& vertices = slot.mesh->vertices;
        auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                              3 * sizeof(float), vertices.size()));
        for (size_t k = 0; k < vertices.size(); ++k)
          for (int c = 0; c < 3; ++c) v[3 * k + c] = static_cast<float>(vertices[k][c]);
        const auto& triangles = slot.mesh->triangles;
        auto* t = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                 3 * sizeof(unsigned), triangles.size()));
        for (size_t k = 0; k < triangles.size(); ++k)
          for (int c = 0; c < 3; ++c) t[3 * k + c] = static_cast<unsigned>(triangles[k][c]);
        rtcSetGeometryIntersectFilterFunction(g, mesh_intersect_filter);
        rtcSetGeometryOccludedFilterFunction(g, mesh_occluded_filter);
      } else {
        g = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_USER);
        rtcSetGeometryUserPrimitiveCount(g, static_cast<unsigned>(slot.boxes.size()));
        rtcSetGeometryBoundsFunction(g, bounds_callback, nullptr);
        rtcSetGeometryIntersectFunction(g, intersect_callback);
        rtcSetGeometryOccludedFunction(g, occluded_callback);
      }
      rtcSetGeometryUserData(g, &slot);
      rtcCommitGeometry(g);
      rtcAttachGeometry(scene, g);
      rtcReleaseGeometry(g);
    }
  }
  rtcCommitScene(im.scene);
  rtcCommitScene(im.shadow_scene);
}

RenderGeometry::RenderGeometry(const Scene& scene) : impl_(std::make_unique<Impl>()) {
  add_eye(scene);
  add_skin(scene);
  add_lens_and_holder(scene);
  add_lights(scene);
  add_mirror_and_display(scene);
  add_spectacles(scene);
  build_embree();
}

void RenderGeometry::add_spectacles(const Scene& scene) {
  const std::optional<SpectacleLens> lens = scene.spectacle_lens();
  if (!lens) return;
  const Spectacles& s = *scene.eye.spectacles;
  films_.push_back(std::make_unique<FilmTable>(s.coating, 1.0, lens->n, scene.wavelength_nm));
  // Both surfaces' normals point away from the eye: the back's into the glass, the front's out of it.
  for (const bool front : {false, true}) {
    Primitive p;
    p.name = front ? "spectacle_front" : "spectacle_back";
    p.shape = SagShape{front ? lens->front : lens->back, {}};
    p.hmd_from_local = front ? lens->hmd_from_front : lens->hmd_from_back;
    p.front = p.back = kGlass;
    p.n_front = front ? 1.0 : lens->n;
    p.n_back = front ? lens->n : 1.0;
    p.film = films_.back().get();
    p.casts_shadows = false;
    see_through_.push_back(static_cast<int>(primitives_.size()));
    add(p);
  }
  if (!(s.frame_width_mm > 0.0)) return;
  // The frame: a closed ring round the rim, 0.5 mm beyond the lens's edge on either side.
  const double r = 0.5 * s.diameter_mm, outer = r + s.frame_width_mm;
  const double z0 = lens->rim_z_min - 0.5, z1 = lens->rim_z_max + 0.5;
  const Face frame = diffuse(s.frame_albedo, MaskClass::kSpectacleFrame);
  for (const double radius : {r, outer}) {
    Primitive wall;
    wall.name = radius == r ? "spectacle_frame_inner" : "spectacle_frame_outer";
    wall.shape = TubeShape{radius, z0, z1};
    wall.hmd_from_local = lens->hmd_from_back;
    wall.front = wall.back = frame;
    add(wall);
  }
  for (const double z : {z0, z1}) {
    Primitive face;
    face.name = z == z0 ? "spectacle_frame_eye_face" : "spectacle_frame_display_face";
    face.shape = SagShape{flat(optics::AnnularAperture{r, outer}), {}};
    face.hmd_from_local = translated(lens->hmd_from_back, Vec3(0, 0, z));
    face.front = face.back = frame;
    add(face);
  }
}

FilmTable::FilmTable(const optics::ThinFilmStack& stack, double n_ambient, double n_substrate,
                     double wavelength_nm)
    : ratio_(n_substrate / n_ambient) {
  for (int i = 0; i <= kSteps; ++i)
    table_.push_back(
        stack.reflectance(wavelength_nm, static_cast<double>(i) / kSteps, n_ambient, n_substrate, true));
}

double FilmTable::reflectance(double cos_incidence, bool from_ambient) const {
  double c = std::clamp(cos_incidence, 0.0, 1.0);
  if (!from_ambient) {  // Snell: the ambient side's cosine of the same ray pair
    const double sin2 = ratio_ * ratio_ * (1.0 - c * c);
    if (sin2 >= 1.0) return 1.0;
    c = std::sqrt(1.0 - sin2);
  }
  const double u = c * kSteps;
  const int i = std::min(static_cast<int>(u), kSteps - 1);
  return table_[i] + (u - i) * (table_[i + 1] - table_[i]);
}

double interface_reflectance(const Primitive& p, double cos_incidence, double n1, double n2) {
  if (p.film) return p.film->reflectance(cos_incidence, n1 <= n2);
  return optics::fresnel(cos_incidence, n1, n2).R();
}

RenderGeometry::~RenderGeometry() = default;

int RenderGeometry::find(const std::string& name) const {
  for (size_t i = 0; i < primitives_.size(); ++i)
    if (primitives_[i].name == name) return static_cast<int>(i);
  return -1;
}

std::optional<Hit> RenderGeometry::intersect(const optics::Ray& ray, int from, double t_max) const {
  Query q;
  rtcInitIntersectContext(&q.context);
  q.primitives = &primitives_;
  q.local_from_hmd = &impl_->local_from_hmd;
  q.ray = ray;
  q.from = from;
  q.t_best = t_max;
  RTCRayHit rayhit{};
  rayhit.ray = embree_ray(ray, t_max);
  rayhit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &q.context, &rayhit);
  if (q.hit.primitive < 0) return std::nullopt;
  return q.hit;
}

bool RenderGeometry::occluded(const Vec3& from_point, int from, const Vec3& to_point, int to) const {
  const Vec3 delta = to_point - from_point;
  const double distance = delta.norm();
  if (!(distance > 0.0)) return false;
  Query q;
  rtcInitIntersectContext(&q.context);
  q.primitives = &primitives_;
  q.local_from_hmd = &impl_->local_from_hmd;
  q.ray = Ray{from_point, delta / distance};
  q.from = from;
  q.skip = to;
  q.t_best = distance - kSelfHitMm;  // nothing at the end point itself counts
  RTCRay ray = embree_ray(q.ray, distance);
  rtcOccluded1(impl_->shadow_scene, &q.context, &ray);
  return q.occluded;
}

double RenderGeometry::transmission(const Vec3& from_point, int from, const Vec3& to_point, int to,
                                    int* crossings) const {
  if (crossings) *crossings = 0;
  if (occluded(from_point, from, to_point, to)) return 0.0;
  double pass = 1.0;
  if (see_through_.empty()) return pass;
  const Vec3 delta = to_point - from_point;
  const double distance = delta.norm();
  for (const int k : see_through_) {
    const Primitive& p = primitives_[k];
    const Ray local = optics::transform(impl_->local_from_hmd[k], Ray{from_point, delta / distance});
    const Crossings c = crossings_local(p, local, k == from ? kSelfHitMm : 0.0, distance);
    for (int i = 0; i < c.count; ++i) {
      if (c.t[i] >= distance - kSelfHitMm) continue;
      const double cos_i = local.direction.dot(c.normal[i]);
      // Along the normal: from the back face's medium into the front face's.
      const double n1 = cos_i > 0.0 ? p.n_back : p.n_front, n2 = cos_i > 0.0 ? p.n_front : p.n_back;
      pass *= 1.0 - interface_reflectance(p, std::abs(cos_i), n1, n2);
      if (crossings) ++*crossings;
    }
  }
  return pass;
}

}  // namespace hmd::sim
