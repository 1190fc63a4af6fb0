#include "hmd/sim/renderer.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numbers>

#include "hmd/core/error.hpp"
#include "hmd/core/random.hpp"
#include "hmd/optics/interaction.hpp"
#include "hmd/sim/haze_lighting.hpp"
#include "hmd/sim/surface_lighting.hpp"

namespace hmd::sim {
namespace {

using optics::Ray;

constexpr double kInvPi = 1.0 / std::numbers::pi;
constexpr int kMaxSamples = 1 << 16;

struct Branch {
  Ray ray;
  double weight = 1.0;
  int from = -1;
  int depth = 0;
  bool main = true;
  /// The path went through the pupil: its branches are traced without roulette down to
  /// kFineWeight, so the Purkinje III/IV images (≈ 1e-3 of the light) come out without fireflies.
  bool fine = false;
  /// The branch descends from a scatter event (haze): the lights it meets are next-event
  /// estimation's there (straight and by the cornea), not counted again.
  bool scattered = false;
};

constexpr double kFineWeight = 1e-6;

/// The radiance of one camera ray (W/(mm²·sr)) and the mask class of its main path.
struct RayRadiance {
  double radiance = 0.0;
  MaskClass mask = MaskClass::kBackground;
};

bool is_specular(FaceKind kind) {
  return kind == FaceKind::kDielectric || kind == FaceKind::kHotMirror;
}

/// A face with dust on it: its primitive, which side is open to the air (the particles' lit face),
/// and its particles.
struct DustyFace {
  int primitive = -1;
  bool exposed_front = false;
  DustLayer layer;
};

/// The frame's dusty faces: the lens's eye-side surface (its normal points into the glass, so its
/// air side is its back) and the hot mirror's coated face (its front faces the eye box), each from
/// its own stream of the dust seed.
std::vector<DustyFace> dusty_faces(const Scene& scene, const RenderGeometry& geometry) {
  std::vector<DustyFace> out;
  const OpticsDust& dust = scene.dust;
  const auto count = [](double weight, int most) { return static_cast<int>(std::lround(weight * most)); };
  if (dust.lens > 0.0 && geometry.lens_eye_side() >= 0) {
    const int k = geometry.lens_eye_side();
    const double radius = optics::aperture_outer_radius(scene.lens.optics.surfaces.front().surface.aperture);
    out.push_back({k, false,
                   DustLayer(count(dust.lens, 200), radius, 0.0, 0.0, geometry.primitives()[k].hmd_from_local,
                             dust.seed, 0xD057)});
  }
  if (dust.hot_mirror > 0.0 && geometry.mirror_front() >= 0) {
    const int k = geometry.mirror_front();
    out.push_back({k, true,
                   DustLayer(count(dust.hot_mirror, 100), 0.0, 0.5 * scene.mirror.width, 0.5 * scene.mirror.height,
                             geometry.primitives()[k].hmd_from_local, dust.seed, 0xD058)});
  }
  return out;
}

/// The light the haze scatters out of the scene into the camera's main path, cached (docs/rendering.md,
/// "Haze and smears"): at every kVeilStep-th pixel centre, for each hazy face the main path meets
/// there, the mean radiance the scene sends back over the Henyey–Greenstein lobe round the reflected
/// direction and over the one round the transmitted direction (kVeilSamples directions a face,
/// shared between the lobes by their weights, counter-based: the same for any thread count). A main
/// path's hit on a face that the 4 nodes round its pixel all met takes their bilinear blend; other
/// hits (off the main path, or at a face's edge) sample one branch.
constexpr int kVeilStep = 32, kVeilSamples = 32, kVeilFaces = 4;
/// The probes' random streams start here, apart from any pixel's.
constexpr std::uint64_t kVeilKey = std::uint64_t{1} << 62;
struct VeilEntry {
  int primitive = -1;
  double reflected = 0.0, transmitted = 0.0;  ///< mean radiance over each lobe, W/(mm²·sr)
};
struct VeilNode {
  std::array<VeilEntry, kVeilFaces> entries{};
  int count = 0;
  const VeilEntry* find(int primitive) const {
    for (int i = 0; i < count; ++i)
      if (entries[i].primitive == primitive) return &entries[i];
    return nullptr;
  }
};
struct Veil {
  int columns = 0, rows = 0;  ///< nodes at pixel origin + (i, j) · kVeilStep
  optics::Vec2 origin = optics::Vec2::Zero();
  std::vector<VeilNode> nodes;
  /// The blended lobe radiances at image position `pixel` for a hit on `primitive`; false unless
  /// the 4 nodes round it all met that face.
  bool at(const optics::Vec2& pixel, int primitive, double& reflected, double& transmitted) const {
    const double fx = (pixel.x() - origin.x()) / kVeilStep, fy = (pixel.y() - origin.y()) / kVeilStep;
    const int i = std::clamp(static_cast<int>(std::floor(fx)), 0, columns - 2),
              j = std::clamp(static_cast<int>(std::floor(fy)), 0, rows - 2);
    const double u = std::clamp(fx - i, 0.0, 1.0), v = std::clamp(fy - j, 0.0, 1.0);
    reflected = transmitted = 0.0;
    for (int k = 0; k < 4; ++k) {
      const VeilEntry* e = nodes[static_cast<size_t>(j + k / 2) * columns + i + k % 2].find(primitive);
      if (!e) return false;
      const double w = (k % 2 ? u : 1.0 - u) * (k / 2 ? v : 1.0 - v);
      reflected += w * e->reflected;
      transmitted += w * e->transmitted;
    }
    return true;
  }
};

/// One path tree from the camera: the pixel kernel.
class Tracer {
 public:
  Tracer(const Scene& scene, const RenderGeometry& geometry, const IrisLighting& iris,
         const IrisPattern& pattern, const ScleraPattern& sclera, const std::vector<DustyFace>& dust,
         const HazeLighting& haze, const SurfaceLighting& surfaces, const RenderOptions& options,
         std::uint64_t key)
      : scene_(scene),
        geometry_(geometry),
        iris_(iris),
        pattern_(pattern),
        sclera_(sclera),
        dust_(dust),
        haze_(haze),
        surfaces_(surfaces),
        options_(options),
        rng_(options.seed, key) {}

  /// The camera ray through image position `pixel` takes the haze's scattered light along its main
  /// path from `veil`.
  void use_veil(const Veil* veil, const optics::Vec2& pixel) {
    veil_ = veil;
    pixel_ = pixel;
  }
  /// Follows the main path only (run with mask_only) and records at each hazy face it meets the
  /// lobes' radiance into `node`.
  void probe_veil(VeilNode* node) { probe_ = node; }

  RayRadiance run(const Ray& camera_ray, bool mask_only) {
    return trace(Branch{camera_ray, 1.0, -1, 0, true}, mask_only);
  }

  RayRadiance trace(const Branch& start, bool mask_only) {
    RayRadiance out;
    bool mask_locked = false;
    top_ = 0;
    stack_[top_++] = start;
    while (top_ > 0) {
      const Branch b = stack_[--top_];
      fine_ = b.fine;
      scattered_ = b.scattered;
      ++stats.rays;
      const std::optional<Hit> hit = geometry_.intersect(b.ray, b.from);
      if (!hit) continue;
      const Primitive& p = geometry_.primitives()[hit->primitive];
      const double dn = b.ray.direction.dot(hit->normal);
      const bool front = dn < 0.0;
      const Face& face = front ? p.front : p.back;
      const Vec3 facing = front ? hit->normal : Vec3(-hit->normal);
      const double cos_i = std::min(1.0, std::abs(dn));
      const double n1 = front ? p.n_front : p.n_back, n2 = front ? p.n_back : p.n_front;
      if (b.main && !mask_locked && !is_specular(face.kind)) out.mask = face.mask;
      const Vec3 reflected = optics::reflect(b.ray.direction, facing);
      switch (face.kind) {
        case FaceKind::kAbsorber:
          break;
        case FaceKind::kEmitter:
          if (!mask_only && !b.scattered) {
            const Light& light = geometry_.lights()[p.light];
            const double area = std::numbers::pi * light.profile.radius * light.profile.radius;
            out.radiance += b.weight * light.profile.intensity(cos_i) / (area * cos_i);
          }
          break;
        case FaceKind::kDisplay:
          if (!mask_only) {
            const Vec3 local = scene_.display.hmd_from_display.inverse() * hit->point;
            out.radiance +=
                b.weight * 1e-6 * scene_.display.emitted(local, scene_.wavelength_nm);  // W/m² → W/mm²
            out.radiance += b.weight * face.albedo * kInvPi *
                            surfaces_.irradiance(*hit, front, facing, stats.shadow_rays);
          }
          break;
        case FaceKind::kSkin:
          if (!mask_only) {
            double factor = 1.0;
            const double e = surfaces_.skin_irradiance(*hit, front, factor, stats.shadow_rays);
            out.radiance += b.weight * std::min(1.0, face.albedo * factor) * kInvPi * e;
          }
          break;
        case FaceKind::kDiffuse:
          if (!mask_only)
            out.radiance += b.weight * face.albedo * kInvPi *
                            surfaces_.irradiance(*hit, front, facing, stats.shadow_rays);
          break;
        case FaceKind::kPupil:
          if (!mask_only && face.albedo > 0.0)
            out.radiance +=
                b.weight * iris_.retro_radiance(-b.ray.direction, face.albedo, scene_.eye.retro_lobe);
          if (b.main) mask_locked = true;  // what lies behind the pupil is the pupil
          if (b.depth < options_.max_depth && top_ < kStack)
            stack_[top_++] = Branch{Ray{hit->point, b.ray.direction},
                                    b.weight,
                                    hit->primitive,
                                    b.depth,
                                    b.main,
                                    true,
                                    b.scattered};
          break;
        case FaceKind::kIris:
          if (!mask_only) {
            const auto [rho, phi] = iris_.polar(hit->point);
            const double albedo = std::min(1.0, face.albedo * pattern_(rho, phi));
            out.radiance += b.weight * albedo * kInvPi * iris_.irradiance(hit->point);
          }
          break;
        case FaceKind::kWetDiffuse: {
          const double r = face.film * optics::fresnel(cos_i, n1, face.film_index).R();
          if (!mask_only) {
            const double albedo = face.mask == MaskClass::kSclera ? face.albedo * sclera_(hit->point) : face.albedo;
            out.radiance += b.weight * (1.0 - r) * albedo * kInvPi *
                            surfaces_.irradiance(*hit, front, facing, stats.shadow_rays);
          }
          check_energy(b.weight, n1, {{b.weight * r, n1}, {b.weight * (1.0 - r) * face.albedo, n1}});
          push(Ray{hit->point, reflected}, b.weight * r, hit->primitive, b.depth, false, mask_only);
          break;
        }
        case FaceKind::kDielectric: {
          double scattered = 0.0;
          const double w = b.weight * dust_clear(b, *hit, front, facing, mask_only, out, mask_locked, scattered);
          const double s = haze_.tis(*hit), keep = 1.0 - s;
          const std::optional<Vec3> refracted = optics::refract(b.ray.direction, facing, n1, n2);
          if (!refracted) {  // total internal reflection
            push(Ray{hit->point, reflected}, w * keep, hit->primitive, b.depth, b.main, mask_only);
            scatter(b, *hit, facing, w * s, 1.0, reflected, 0.0, refracted, mask_only, out);
            break;
          }
          const double r = interface_reflectance(p, cos_i, n1, n2);
          push(Ray{hit->point, reflected}, w * r * keep, hit->primitive, b.depth, b.main && r > 0.5,
               mask_only);
          // Radiance over n² is what a ray conserves: a camera path entering a denser medium sees
          // that medium's radiance scaled by (n1/n2)².
          const double squeeze = (n1 / n2) * (n1 / n2);
          check_energy(b.weight, n1,
                       {{w * r * keep, n1},
                        {w * (1.0 - r) * squeeze * keep, n2},
                        {scattered, n1},
                        {w * s * r, n1},
                        {w * s * (1.0 - r) * squeeze, n2}});
          push(Ray{hit->point, *refracted}, w * (1.0 - r) * squeeze * keep, hit->primitive, b.depth,
               b.main && r <= 0.5, mask_only);
          scatter(b, *hit, facing, w * s, r, reflected, (1.0 - r) * squeeze, refracted, mask_only, out);
          break;
        }
        case FaceKind::kHotMirror: {
          double scattered = 0.0;
          const double w = b.weight * dust_clear(b, *hit, front, facing, mask_only, out, mask_locked, scattered);
          // The coating's curves are given for the angle of incidence in air; from the glass side
          // that is the angle the light has (or would have) in air.
          const double sin_i = std::sqrt(std::max(0.0, 1.0 - cos_i * cos_i));
          const double sin_air = n1 * sin_i;
          const double s = haze_.tis(*hit), keep = 1.0 - s;
          const std::optional<Vec3> refracted = optics::refract(b.ray.direction, facing, n1, n2);
          if (sin_air >= 1.0 || !refracted) {
            push(Ray{hit->point, reflected}, w * keep, hit->primitive, b.depth, b.main, mask_only);
            scatter(b, *hit, facing, w * s, 1.0, reflected, 0.0, refracted, mask_only, out);
            break;
          }
          const double angle = std::asin(sin_air);
          const double r = p.coating->reflectance(scene_.wavelength_nm, angle);
          const double t = p.coating->transmittance(scene_.wavelength_nm, angle);
          const double squeeze = (n1 / n2) * (n1 / n2), transmitted = w * t * (n1 / n2) * (n1 / n2);
          check_energy(b.weight, n1,
                       {{w * r * keep, n1},
                        {transmitted * keep, n2},
                        {scattered, n1},
                        {w * s * r, n1},
                        {w * s * t * squeeze, n2}});
          push(Ray{hit->point, reflected}, w * r * keep, hit->primitive, b.depth, b.main && r >= t,
               mask_only);
          push(Ray{hit->point, *refracted}, transmitted * keep, hit->primitive, b.depth, b.main && r < t,
               mask_only);
          scatter(b, *hit, facing, w * s, r, reflected, t * squeeze, refracted, mask_only, out);
          break;
        }
      }
    }
    return out;
  }

  core::Rng& rng() { return rng_; }
  RenderStats stats;

 private:
  /// Dust on the face a branch meets: the share of its light that passes the particles (1 where
  /// clean). A particle stopping at least half the main path's light is what the mask shows there;
  /// met on its exposed face it reflects its albedo of the direct light diffusely, a share
  /// `scattered` of the branch's weight (coverage × albedo).
  double dust_clear(const Branch& b, const Hit& hit, bool front, const Vec3& facing, bool mask_only,
                    RayRadiance& out, bool& mask_locked, double& scattered) {
    for (const DustyFace& d : dust_) {
      if (d.primitive != hit.primitive) continue;
      const DustCover c = d.layer.at(hit.point);
      if (c.coverage <= 0.0) return 1.0;
      if (b.main && !mask_locked && c.coverage >= 0.5) {
        out.mask = MaskClass::kDust;
        mask_locked = true;
      }
      if (front == d.exposed_front) {
        scattered = b.weight * c.coverage * c.albedo;
        if (!mask_only)
          out.radiance += scattered * kInvPi * direct_irradiance(scene_, geometry_, hit, facing, stats.shadow_rays);
      }
      return 1.0 - c.coverage;
    }
    return 1.0;
  }

  /// Haze at a hit: a share `w` of the branch's weight leaves the specular directions for the
  /// Henyey–Greenstein lobes round them, `r` of it round `reflected` and `t` (the radiance squeeze
  /// included) round `refracted`. The lights are reached by next-event estimation (HazeLighting);
  /// one branch, drawn from the two lobes, sees the rest of the scene. Both go by the branches'
  /// roulette. A drawn direction that crosses the surface is lost (the lobe's share beyond its
  /// horizon; named in docs/rendering.md).
  void scatter(const Branch& b, const Hit& hit, const Vec3& facing, double w, double r, const Vec3& reflected,
               double t, const std::optional<Vec3>& refracted, bool mask_only, RayRadiance& out) {
    if (probe_) {
      if (b.main) probe_lobes(b, hit, facing, r, reflected, t, refracted);
      return;
    }
    if (!(w > 0.0) || mask_only) return;
    if (double lit = w; survives(lit))
      out.radiance += lit * haze_.glare(hit, facing, r, reflected, t, refracted, stats.shadow_rays);
    double lobe_r = 0.0, lobe_t = 0.0;
    if (b.main && veil_ && veil_->at(pixel_, hit.primitive, lobe_r, lobe_t)) {
      out.radiance += w * (r * lobe_r + (refracted ? t * lobe_t : 0.0));
      return;
    }
    // One branch: the reflected lobe with probability r / (r + t), else the transmitted one.
    const double both = refracted ? r + t : r;
    double weight = w * both;
    if (!(both > 0.0) || !survives(weight)) return;
    const bool reflecting = !refracted || rng_.uniform() * both < r;
    const Vec3 d = optics::sample_henyey_greenstein(reflecting ? reflected : *refracted, kHazeAsymmetry,
                                                    rng_.uniform(), rng_.uniform());
    if ((d.dot(facing) > 0.0) == reflecting)
      push(Ray{hit.point, d}, weight, hit.primitive, b.depth, false, false, true);
  }

  /// The veil's node: each lobe's mean radiance at a hazy face of the main path, from its share of
  /// kVeilSamples directions (at least 2 a lobe, stratified); a direction crossing the surface
  /// brings nothing.
  void probe_lobes(const Branch& b, const Hit& hit, const Vec3& facing, double r, const Vec3& reflected,
                   double t, const std::optional<Vec3>& refracted) {
    if (!haze_.hazy(hit.primitive) || probe_->count == kVeilFaces) return;
    VeilEntry e;
    e.primitive = hit.primitive;
    const double share = refracted && r + t > 0.0 ? r / (r + t) : 1.0;
    for (const bool reflecting : {true, false}) {
      if (!reflecting && !refracted) break;
      const int n =
          std::clamp(static_cast<int>(std::lround(kVeilSamples * (reflecting ? share : 1.0 - share))), 2,
                     kVeilSamples - 2);
      // Stratified: one direction in each of n equal bands of the lobe's polar distribution, their
      // azimuths a golden-ratio sequence from a random start (each direction is still the lobe's).
      double sum = 0.0;
      const double start = rng_.uniform();
      for (int k = 0; k < n; ++k) {
        const double polar = (k + rng_.uniform()) / n,
                     azimuth = std::fmod(start + 0.6180339887498949 * k, 1.0);
        const Vec3 d = optics::sample_henyey_greenstein(reflecting ? reflected : *refracted, kHazeAsymmetry,
                                                        polar, azimuth);
        if ((d.dot(facing) > 0.0) != reflecting) continue;
        Tracer lobe(scene_, geometry_, iris_, pattern_, sclera_, dust_, haze_, surfaces_, options_,
                    rng_.next());
        sum +=
            lobe.trace(Branch{Ray{hit.point, d}, 1.0, hit.primitive, b.depth + 1, false, false, true}, false)
                .radiance;
        stats.rays += lobe.stats.rays;
        stats.shadow_rays += lobe.stats.shadow_rays;
        stats.energy_gains += lobe.stats.energy_gains;
      }
      (reflecting ? e.reflected : e.transmitted) = sum / n;
    }
    probe_->entries[probe_->count++] = e;
  }

  /// Energy bookkeeping at a split: a branch's throughput is its weight times n² of the medium it
  /// travels in (the camera's air: 1); the children's throughputs (and a diffuse part) must not
  /// exceed the parent's.
  void check_energy(double weight, double n, std::initializer_list<std::pair<double, double>> children) {
    double sum = 0.0;
    for (const auto& [w, nc] : children) {
      sum += w * nc * nc;
      stats.max_throughput = std::max(stats.max_throughput, w * nc * nc);
    }
    if (sum > weight * n * n * (1.0 + 1e-12)) ++stats.energy_gains;
  }

  /// Russian roulette on a branch (or an estimate) of `weight`: lighter than the split weight it
  /// survives with probability weight / split and then carries the split weight; false: cut.
  bool survives(double& weight) {
    const double split = fine_ ? kFineWeight : options_.split_weight;
    if (weight >= split) return true;
    if (rng_.uniform() * split >= weight) return false;
    weight = split;
    return true;
  }

  void push(const Ray& ray, double weight, int from, int depth, bool main, bool mask_only,
            bool scatter = false) {
    if (depth + 1 > options_.max_depth || top_ >= kStack) return;
    if (mask_only) {
      if (main) stack_[top_++] = Branch{ray, weight, from, depth + 1, true};
      return;
    }
    if (!(weight > 0.0)) return;
    if (!main && !survives(weight)) return;  // the main path is never cut (the mask follows it)
    stack_[top_++] = Branch{ray, weight, from, depth + 1, main, fine_, scattered_ || scatter};
  }

  static constexpr int kStack = 64;
  const Scene& scene_;
  const RenderGeometry& geometry_;
  const IrisLighting& iris_;
  const IrisPattern& pattern_;
  const ScleraPattern& sclera_;
  const std::vector<DustyFace>& dust_;
  const HazeLighting& haze_;
  const SurfaceLighting& surfaces_;
  const RenderOptions& options_;
  core::Rng rng_;
  Branch stack_[kStack];
  int top_ = 0;
  bool fine_ = false;       ///< the branch being expanded went through the pupil
  bool scattered_ = false;  ///< … descends from a scatter event
  const Veil* veil_ = nullptr;
  optics::Vec2 pixel_ = optics::Vec2::Zero();
  VeilNode* probe_ = nullptr;
};

/// The camera ray through image position `pixel` (HMD frame); with a focus distance, through a point
/// of the thin lens's aperture (u, v uniform).
std::optional<Ray> camera_ray(const Scene& scene, const optics::Vec2& pixel, double u, double v) {
  const std::optional<Ray> r = scene.camera.intrinsics.pixel_ray(pixel);
  if (!r) return std::nullopt;
  Ray ray = *r;
  const Sensor& sensor = scene.camera.sensor;
  if (sensor.focus_distance_mm > 0.0) {
    const Vec3 focus = ray.direction * (sensor.focus_distance_mm / ray.direction.z());
    const double aperture = 0.5 * sensor.focal_length_mm(scene.camera.intrinsics) / sensor.f_number;
    const double radius = aperture * std::sqrt(u), angle = 2.0 * std::numbers::pi * v;
    const Vec3 lens(radius * std::cos(angle), radius * std::sin(angle), 0.0);
    ray = Ray{lens, (focus - lens).normalized()};
  }
  return optics::transform(scene.camera.hmd_from_camera, ray);
}

}  // namespace

std::string RenderOptions::validate() const {
  if (spp < 1 || spp > kMaxSamples) return "spp must lie within 1.." + std::to_string(kMaxSamples);
  if (!(split_weight > 0.0 && split_weight <= 1.0)) return "split_weight must lie within (0, 1]";
  if (max_depth < 1 || max_depth > 48) return "max_depth must lie within 1..48";
  if (threads < 0 || threads > 1024) return "threads must lie within 0..1024 (0: every core)";
  if (window[0] < 0 || window[1] < 0 || window[2] < 0 || window[3] < 0)
    return "window must be {x, y, width, height} with non-negative entries";
  return {};
}

std::string RenderOptions::window_outside(int width, int height) const {
  if (window[2] == 0) return {};
  if (window[2] < 1 || window[3] < 1 || window[0] + window[2] > width || window[1] + window[3] > height)
    return std::to_string(window[0]) + "," + std::to_string(window[1]) + "," + std::to_string(window[2]) +
           "," + std::to_string(window[3]) + " does not lie inside the " + std::to_string(width) + "x" +
           std::to_string(height) + " image";
  return {};
}

RenderResult render(const Scene& scene, const RenderOptions& options, const RenderProgress& progress) {
  using Clock = std::chrono::steady_clock;
  RenderResult out;
  const optics::Camera& cam = scene.camera.intrinsics;
  if (const std::string why = options.window_outside(cam.width, cam.height); !why.empty())
    throw ParameterError("window", why);
  out.width = cam.width;
  out.height = cam.height;
  out.radiance.assign(static_cast<size_t>(cam.width) * cam.height, 0.0f);
  out.mask.assign(out.radiance.size(), static_cast<std::uint8_t>(MaskClass::kBackground));
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  const RenderGeometry geometry(scene);
  const IrisPattern pattern(scene.eye.iris_texture());
  const ScleraPattern sclera(scene.eye.sclera_texture(), scene.eye.hmd_from_eye(), scene.eye.eyeball_radius,
                             std::asin(std::min(1.0, scene.eye.clear_cornea_radius() / scene.eye.eyeball_radius)));
  const std::vector<DustyFace> dust = dusty_faces(scene, geometry);
  const HazeLighting haze(scene, geometry);
  const auto t0 = Clock::now();
  std::optional<IrisLighting> iris;
  std::optional<SurfaceLighting> surfaces;
  arena.execute([&] {
    iris.emplace(scene, geometry);
    surfaces.emplace(scene, geometry);
  });
  const auto t1 = Clock::now();
  const int grid = static_cast<int>(std::lround(std::sqrt(options.spp)));
  const bool stratified = grid * grid == options.spp;
  // A single pinhole sample at the pixel centre already follows the mask's path.
  const bool mask_from_sample = options.spp == 1 && scene.camera.sensor.focus_distance_mm == 0.0;
  std::atomic<std::uint64_t> rays{0}, shadow_rays{0}, gains{0};
  std::atomic<double> max_throughput{0.0};
  std::atomic<int> rows_done{0};
  int x0 = 0, y0 = 0, x1 = cam.width, y1 = cam.height;
  if (options.window[2] > 0) {
    x0 = options.window[0];
    y0 = options.window[1];
    x1 = x0 + options.window[2];
    y1 = y0 + options.window[3];
  }
  // The haze's veil over the window's pixels (its nodes solved side by side before the frame).
  Veil veil;
  if (haze.on() && options.cached_veil) {
    const int i0 = x0 / kVeilStep, j0 = y0 / kVeilStep;
    veil.columns = (x1 - 1) / kVeilStep - i0 + 2;
    veil.rows = (y1 - 1) / kVeilStep - j0 + 2;
    veil.origin = optics::Vec2(i0 * kVeilStep, j0 * kVeilStep);
    veil.nodes.resize(static_cast<size_t>(veil.columns) * veil.rows);
    arena.execute([&] {
      tbb::parallel_for(0, static_cast<int>(veil.nodes.size()), [&](int n) {
        const std::optional<Ray> centre = camera_ray(
            scene, veil.origin + kVeilStep * optics::Vec2(n % veil.columns, n / veil.columns), 0.0, 0.0);
        if (!centre) return;
        // Keyed by the node's place in the whole frame's grid: a window's pixels come out as the frame's.
        const std::uint64_t node =
            static_cast<std::uint64_t>(j0 + n / veil.columns) * (cam.width / kVeilStep + 2) +
            static_cast<std::uint64_t>(i0 + n % veil.columns);
        Tracer probe(scene, geometry, *iris, pattern, sclera, dust, haze, *surfaces, options,
                     kVeilKey + node);
        probe.probe_veil(&veil.nodes[static_cast<size_t>(n)]);
        probe.run(*centre, true);
        rays += probe.stats.rays;
        shadow_rays += probe.stats.shadow_rays;
        gains += probe.stats.energy_gains;
      });
    });
  }
  // Outside a window only the mask is traced (one path a pixel centre), so that labels and the
  // pupil's visibility, which read the mask, never depend on the window.
  const auto trace_mask = [&](int x, int y) {
    if (const std::optional<Ray> centre = camera_ray(scene, optics::Vec2(x, y), 0.0, 0.0)) {
      Tracer tracer(scene, geometry, *iris, pattern, sclera, dust, haze, *surfaces, options, 0);
      out.mask[static_cast<std::size_t>(y) * cam.width + x] = static_cast<std::uint8_t>(tracer.run(*centre, true).mask);
    }
  };
  const int rows = y1 - y0;
  arena.execute([&] {
    tbb::parallel_for(0, cam.height, [&](int y) {
      const bool inside = y >= y0 && y < y1;
      if (options.mask_outside_window)
        for (int x = 0; x < cam.width; ++x)
          if (!inside || x < x0 || x >= x1) trace_mask(x, y);
      if (!inside) return;
      std::uint64_t row_rays = 0, row_shadow = 0, row_gains = 0;
      double row_throughput = 0.0;
      for (int x = x0; x < x1; ++x) {
        const std::uint64_t pixel = static_cast<std::uint64_t>(y) * cam.width + x;
        double sum = 0.0;
        for (int s = 0; s < options.spp; ++s) {
          Tracer tracer(scene, geometry, *iris, pattern, sclera, dust, haze, *surfaces, options,
                        pixel * kMaxSamples + s);
          core::Rng& rng = tracer.rng();
          double u = rng.uniform(), v = rng.uniform();
          if (!options.jitter || options.spp == 1) u = v = 0.5;  // one sample: the pixel centre
          if (stratified) {
            u = (s % grid + u) / grid;
            v = (s / grid + v) / grid;
          }
          const double a = rng.uniform(), b = rng.uniform();
          const std::optional<Ray> ray = camera_ray(scene, optics::Vec2(x - 0.5 + u, y - 0.5 + v), a, b);
          if (!ray) continue;
          if (!veil.nodes.empty()) tracer.use_veil(&veil, optics::Vec2(x - 0.5 + u, y - 0.5 + v));
          const RayRadiance traced = tracer.run(*ray, false);
          sum += traced.radiance;
          if (mask_from_sample) out.mask[pixel] = static_cast<std::uint8_t>(traced.mask);
          row_rays += tracer.stats.rays;
          row_shadow += tracer.stats.shadow_rays;
          row_gains += tracer.stats.energy_gains;
          row_throughput = std::max(row_throughput, tracer.stats.max_throughput);
        }
        out.radiance[pixel] = static_cast<float>(1e6 * sum / options.spp);  // W/mm² → W/m²
        if (!mask_from_sample) trace_mask(x, y);
      }
      rays += row_rays;
      shadow_rays += row_shadow;
      gains += row_gains;
      for (double seen = max_throughput.load();
           row_throughput > seen && !max_throughput.compare_exchange_weak(seen, row_throughput);) {
      }
      const int done = ++rows_done;
      if (progress) progress(done, rows);
    });
  });
  out.stats.rays = rays;
  out.stats.shadow_rays = shadow_rays;
  out.stats.energy_gains = gains;
  out.stats.max_throughput = max_throughput;
  out.stats.lighting_seconds = std::chrono::duration<double>(t1 - t0).count();
  out.stats.seconds = std::chrono::duration<double>(Clock::now() - t1).count();
  return out;
}

}  // namespace hmd::sim
