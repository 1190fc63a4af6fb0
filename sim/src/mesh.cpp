#include "hmd/sim/mesh.hpp"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <filesystem>
#include <numbers>
#include <sstream>

#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/random.hpp"
#include "hmd/core/text.hpp"

namespace hmd::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kMetresPerMm = 1e-3;

/// The lid margins over the fissure, as elevation angles (rad) at azimuth u.
struct Margins {
  double upper, lower;
};

/// Eye half-open shapes (angles on the lid sphere, from a typical adult eye: fissure ≈ 30 mm wide,
/// upper lid ≈ 1.5 mm over the iris top, lower lid at the lower limbus).
constexpr double kFissureHalfWidth = 52.0 * kDeg;
constexpr double kCanthus = -3.0 * kDeg;      // where the lids meet at the corners
constexpr double kUpperOpen = 21.0 * kDeg;    // upper margin's apex, open
constexpr double kLowerOpen = -23.0 * kDeg;   // lower margin's lowest point, open
constexpr double kClosedDip = -9.0 * kDeg;    // the closed lids' meeting line, at the middle
constexpr double kUpperFollow = 16.0 * kDeg;  // margin shift for 30° of upward gaze
constexpr double kLowerFollow = 8.0 * kDeg;
constexpr double kSheetAzimuth = 75.0 * kDeg;    // the sheet's horizontal half-extent
constexpr double kSheetElevation = 62.0 * kDeg;  // its vertical half-extent

/// 0 at the canthi, 1 mid-fissure.
double opening_profile(double u) {
  const double a = std::abs(u) / kFissureHalfWidth;
  return a >= 1.0 ? 0.0 : std::pow(std::cos(0.5 * std::numbers::pi * a), 0.7);
}

Margins margins(double u, double closed, double gaze_up) {
  const double s = opening_profile(u);
  const double upper_open = kCanthus + (kUpperOpen - kCanthus) * s;
  const double lower_open = kCanthus + (kLowerOpen - kCanthus) * s;
  const double shut = kCanthus + (kClosedDip - kCanthus) * s;
  return {upper_open + closed * (shut - upper_open) + gaze_up * kUpperFollow * s,
          lower_open + closed * (shut - lower_open) + gaze_up * kLowerFollow * s};
}

/// x lies within [lo, hi] (false for NaN): the options' range checks.
bool within(double x, double lo, double hi) {
  return x >= lo && x <= hi;
}

Vec3 on_sphere(double radius, double u, double v) {
  return radius * Vec3(std::sin(u) * std::cos(v), std::sin(v), std::cos(u) * std::cos(v));
}

/// Vertex positions for one morph state (closed, gaze_up as blend amounts).
std::vector<Vec3> eyelid_positions(const EyelidOptions& o, double closed, double gaze_up) {
  std::vector<Vec3> p;
  for (int lid = 0; lid < 2; ++lid) {  // 0 upper, 1 lower
    const double edge = lid == 0 ? kSheetElevation : -kSheetElevation;
    for (int c = 0; c <= o.columns; ++c) {
      const double u = -kSheetAzimuth + 2.0 * kSheetAzimuth * c / o.columns;
      const Margins m = margins(u, closed, gaze_up);
      const double margin = lid == 0 ? m.upper : m.lower;
      // The ribbon (inner edge, outer edge) and the sheet keep separate vertices along the margin,
      // so the 90° crease between them is not smoothed over by shared vertex normals.
      p.push_back(on_sphere(o.margin_radius, u, margin));
      p.push_back(on_sphere(o.lid_radius, u, margin));
      for (int r = 0; r <= o.rows; ++r) {
        const double f = std::pow(static_cast<double>(r) / o.rows, 1.6);  // rows dense at the margin
        p.push_back(on_sphere(o.lid_radius, u, margin + (edge - margin) * f));
      }
    }
  }
  return p;
}

/// Lashes: curved, tapering ribbons rooted along each lid margin, curling away from the eye.
constexpr int kLashSegments = 4;
constexpr int kLashesPerClump = 5;

/// One lash's draws, the same for every morph state.
struct Lash {
  bool upper = true;
  double u = 0.0;          ///< root azimuth, rad
  double clump_u = 0.0;    ///< its clump's mean root azimuth, rad
  double length = 0.0;     ///< mm
  double start = 0.0;      ///< angle from the radial at the root, rad
  double curl = 0.0;       ///< turn from root to tip, rad
};

std::vector<Lash> lash_layout(const LashOptions& l) {
  std::vector<Lash> lashes;
  for (int lid = 0; lid < 2; ++lid) {
    const bool upper = lid == 0;
    const int count = l.count(upper);
    const size_t first = lashes.size();
    for (int k = 0; k < count; ++k) {
      core::Rng rng(l.seed, static_cast<std::uint64_t>(lid) << 32 | static_cast<std::uint64_t>(k));
      const double jitter = rng.uniform() - 0.5, n_length = rng.normal(), n_start = rng.normal(),
                   n_curl = rng.normal();
      Lash lash;
      lash.upper = upper;
      lash.u = 0.85 * kFissureHalfWidth * (2.0 * (k + 0.5 + l.root_jitter * jitter) / count - 1.0);
      const double mid = upper ? l.upper_length_mm : l.lower_length_mm;
      lash.length = mid * (l.canthal_length + (1.0 - l.canthal_length) * opening_profile(lash.u)) *
                    std::max(0.3, 1.0 + l.length_spread * n_length);
      lash.start = (25.0 + l.angle_spread_deg * n_start) * kDeg;
      lash.curl = (l.curl_deg + l.angle_spread_deg * n_curl) * kDeg;
      lashes.push_back(lash);
    }
    for (size_t c = first; c < lashes.size(); c += kLashesPerClump) {
      const size_t end = std::min(lashes.size(), c + kLashesPerClump);
      double mean = 0.0;
      for (size_t k = c; k < end; ++k) mean += lashes[k].u / static_cast<double>(end - c);
      for (size_t k = c; k < end; ++k) lashes[k].clump_u = mean;
    }
  }
  return lashes;
}

std::vector<Vec3> lash_positions(const EyelidOptions& o, const LashOptions& l, const std::vector<Lash>& layout,
                                 double closed, double gaze_up) {
  const double width = l.thickness_mm * (1.0 + 1.5 * l.mascara);
  const double clumping = std::min(1.0, l.clumping + 0.4 * l.mascara);
  std::vector<Vec3> p;
  for (const Lash& lash : layout) {
    const double up = lash.upper ? 1.0 : -1.0, u = lash.u;
    const Margins m = margins(u, closed, gaze_up);
    const double v = lash.upper ? m.upper : m.lower;
    const Vec3 radial = on_sphere(1.0, u, v);
    const Vec3 across(std::cos(u), 0.0, -std::sin(u));
    const Vec3 along(-std::sin(u) * std::sin(v), std::cos(v), -std::cos(u) * std::sin(v));
    // The tips gather towards the clump's centre line, quadratically along the lash.
    const double gather = clumping * (lash.clump_u - u) * o.lid_radius * std::cos(v);
    Vec3 point = on_sphere(o.lid_radius - 0.2, u, v);
    for (int j = 0; j <= kLashSegments; ++j) {
      const double s = static_cast<double>(j) / kLashSegments;
      const double half_width = 0.5 * width * (1.0 - 0.6 * s);
      const Vec3 centre = point + (gather * s * s) * across;
      p.push_back(centre - half_width * across);
      p.push_back(centre + half_width * across);
      const double angle = lash.start + lash.curl * s;  // from the radial towards the lid's "up"
      point += (lash.length / kLashSegments) * (std::cos(angle) * radial + up * std::sin(angle) * along);
    }
  }
  return p;
}

/// The positions and morph targets of a mesh whose positions are a function of (closed, gaze_up).
template <class Positions>
void add_lid_targets(MorphMesh& mesh, const Positions& positions) {
  mesh.positions = positions(0.0, 0.0);
  const std::vector<Vec3> closed = positions(1.0, 0.0), up = positions(0.0, 1.0);
  mesh.target_names = {"closed", "gaze_up_30"};
  mesh.targets.assign(2, {});
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    mesh.targets[0].push_back(closed[i] - mesh.positions[i]);
    mesh.targets[1].push_back(up[i] - mesh.positions[i]);
  }
}

}  // namespace

LashOptions LashOptions::comb() {
  LashOptions l;
  l.upper_count = 64;
  l.lower_count = 36;
  l.upper_length_mm = 8.0;
  l.lower_length_mm = 5.0;
  l.canthal_length = 1.0;
  l.length_spread = l.angle_spread_deg = l.root_jitter = l.clumping = 0.0;
  l.thickness_mm = 0.12;
  return l;
}

int LashOptions::count(bool upper) const {
  return std::max(1, static_cast<int>(std::lround((upper ? upper_count : lower_count) * density)));
}

std::string LashOptions::validate() const {
  if (!(upper_count >= 1 && upper_count <= 400 && lower_count >= 1 && lower_count <= 400))
    return "upper_count and lower_count must lie within 1..400";
  if (!within(density, 0.25, 2.0)) return "density must lie within [0.25, 2]";
  if (!within(upper_length_mm, 1.0, 20.0) || !within(lower_length_mm, 1.0, 20.0))
    return "upper_length_mm and lower_length_mm must lie within [1, 20] mm";
  if (!within(canthal_length, 0.2, 1.0)) return "canthal_length must lie within [0.2, 1]";
  if (!within(length_spread, 0.0, 0.5)) return "length_spread must lie within [0, 0.5]";
  if (!within(curl_deg, 0.0, 120.0)) return "curl_deg must lie within [0, 120]";
  if (!within(angle_spread_deg, 0.0, 30.0)) return "angle_spread_deg must lie within [0, 30]";
  if (!within(root_jitter, 0.0, 1.0)) return "root_jitter must lie within [0, 1]";
  if (!within(clumping, 0.0, 1.0)) return "clumping must lie within [0, 1]";
  if (!within(thickness_mm, 0.02, 0.5)) return "thickness_mm must lie within [0.02, 0.5] mm";
  if (!within(reflectance, 0.0, 1.0)) return "reflectance must lie within [0, 1]";
  if (!within(mascara, 0.0, 1.0)) return "mascara must lie within [0, 1]";
  if (!within(gloss, 0.0, 1.0)) return "gloss must lie within [0, 1]";
  return {};
}

MorphMesh generate_lashes(const EyelidOptions& o, const LashOptions& l) {
  MorphMesh mesh;
  mesh.name = "lashes";
  mesh.material = "lashes";
  mesh.albedo = l.reflectance * (1.0 - 0.7 * l.mascara);
  const std::vector<Lash> layout = lash_layout(l);
  add_lid_targets(mesh, [&](double closed, double up) { return lash_positions(o, l, layout, closed, up); });
  for (size_t lash = 0; lash < layout.size(); ++lash)
    for (int j = 0; j < kLashSegments; ++j) {
      const int a = static_cast<int>(lash) * 2 * (kLashSegments + 1) + 2 * j;
      mesh.triangles.push_back({a, a + 1, a + 2});
      mesh.triangles.push_back({a + 1, a + 3, a + 2});
    }
  return mesh;
}

MorphMesh generate_tear_meniscus(const EyelidOptions& o, double height_mm, double eyeball_radius) {
  constexpr int kColumns = 96, kSegments = 4;
  MorphMesh mesh;
  mesh.name = "tear_meniscus";
  mesh.material = "tear_meniscus";
  mesh.albedo = 0.5;
  const auto positions = [&](double closed, double up) {
    std::vector<Vec3> p;
    for (int lid = 0; lid < 2; ++lid) {
      const double towards_fissure = lid == 0 ? -1.0 : 1.0;  // the upper lid's fissure lies below its margin
      for (int c = 0; c <= kColumns; ++c) {
        const double u = kFissureHalfWidth * (2.0 * c / kColumns - 1.0);
        const Margins m = margins(u, closed, up);
        const double v = lid == 0 ? m.upper : m.lower;
        // Towards the canthi the meniscus thins with the fissure.
        const double h = height_mm * std::sqrt(opening_profile(u));
        const Vec3 a = on_sphere(o.margin_radius, u, v), corner = on_sphere(eyeball_radius, u, v);
        const Vec3 b = on_sphere(eyeball_radius + 1e-3, u, v + towards_fissure * h / eyeball_radius);
        for (int k = 0; k <= kSegments; ++k) {
          const double t = static_cast<double>(k) / kSegments;
          p.push_back((1 - t) * (1 - t) * a + 2 * t * (1 - t) * corner + t * t * b);
        }
      }
    }
    return p;
  };
  add_lid_targets(mesh, positions);
  for (int lid = 0; lid < 2; ++lid)
    for (int c = 0; c < kColumns; ++c)
      for (int k = 0; k < kSegments; ++k) {
        const int a = (lid * (kColumns + 1) + c) * (kSegments + 1) + k, b = a + kSegments + 1;
        mesh.triangles.push_back({a, a + 1, b});  // both faces are wet: the winding does not matter
        mesh.triangles.push_back({a + 1, b + 1, b});
      }
  return mesh;
}

std::string CaruncleOptions::validate() const {
  if (!within(width_mm, 1.0, 5.0)) return "width_mm must lie within [1, 5] mm";
  if (!within(height_mm, 1.5, 6.0)) return "height_mm must lie within [1.5, 6] mm";
  if (!within(elevation_mm, 0.2, 2.0)) return "elevation_mm must lie within [0.2, 2] mm";
  if (!within(albedo, 0.0, 1.0)) return "albedo must lie within [0, 1]";
  if (!within(plica_width_mm, 0.0, 3.0)) return "plica_width_mm must lie within [0, 3] mm (0: no plica)";
  if (!within(plica_albedo, 0.0, 1.0)) return "plica_albedo must lie within [0, 1]";
  return {};
}

std::vector<MorphMesh> generate_caruncle(const CaruncleOptions& o, double eyeball_radius, double nasal,
                                         const Vec3& optical_axis, double limbus_angle) {
  const double radius = eyeball_radius;
  // Points as (azimuth towards the nose, elevation, radius); the caruncle's medial half lies under
  // the canthus, where the lids meet.
  struct Polar {
    double u, v, r;
  };
  const double half_u = 0.5 * o.width_mm / radius, half_v = 0.5 * o.height_mm / radius;
  const double centre_u = kFissureHalfWidth - half_u;
  constexpr int kRings = 10, kSegments = 40;
  core::Rng rng(o.seed, 0xCA7);
  std::array<std::array<double, 2>, 6> lobules;
  for (auto& l : lobules) {
    const double a = 2.0 * std::numbers::pi * rng.uniform(), d = 0.7 * std::sqrt(rng.uniform());
    l = {d * std::cos(a), d * std::sin(a)};
  }
  const auto mound = [&](double x, double y) {  // x, y: the footprint's unit disc
    // A rounded profile meeting the globe at the footprint's rim (10 µm above it, clear of the
    // sclera's sphere between vertices), lobulated: up to a tenth of its height more where one of
    // six lobules rises.
    double lobe = 0.0;
    for (const auto& l : lobules)
      lobe =
          std::max(lobe, std::exp(-((x - l[0]) * (x - l[0]) + (y - l[1]) * (y - l[1])) / (2 * 0.25 * 0.25)));
    const double inside = std::max(0.0, 1.0 - x * x - y * y);
    return radius + 0.01 +
           o.elevation_mm * (std::pow(inside, 0.7) + 0.1 * lobe * std::min(1.0, 4.0 * inside));
  };
  std::vector<Polar> caruncle{{centre_u, kCanthus, mound(0.0, 0.0)}};
  for (int i = 1; i <= kRings; ++i)
    for (int j = 0; j < kSegments; ++j) {
      const double rho = static_cast<double>(i) / kRings, phi = 2.0 * std::numbers::pi * j / kSegments;
      const double x = rho * std::cos(phi), y = rho * std::sin(phi);
      caruncle.push_back({centre_u + half_u * x, kCanthus + half_v * y, mound(x, y)});
    }
  // The plica: rows up the fold (its ends under both lids at any lid pose), columns from its free
  // edge (lifted 0.15 mm) to its base on the globe, 0.3 mm lateral of the caruncle; the crescent's
  // width w0 √(1 − t²) and its base bowed by 0.8 w0, so that the free edge is concave towards the
  // cornea over the middle of the fold.
  std::vector<Polar> plica;
  constexpr int kRows = 32, kColumns = 4;
  const double width = o.plica_width_mm / radius, base_mid = kFissureHalfWidth - 2.0 * half_u - 0.3 / radius;
  if (width > 0.0) {
    const double top = margins(base_mid, 0.0, 2.0).upper + 3.0 * kDeg,
                 bottom = margins(base_mid, 0.0, -2.0).lower - 3.0 * kDeg;
    for (int i = 0; i <= kRows; ++i) {
      const double t = 2.0 * i / kRows - 1.0;
      const double base = base_mid - 0.8 * width * t * t, edge = base - width * std::sqrt(1.0 - t * t);
      for (int k = 0; k <= kColumns; ++k) {
        const double s = static_cast<double>(k) / kColumns;
        plica.push_back({edge + s * (base - edge), 0.5 * (top + bottom) + 0.5 * t * (top - bottom),
                         radius + 0.01 + 0.15 * (1.0 - s) * (1.0 - s)});
      }
    }
  }
  // Pushed ahead of the limbus: where the limbus (widened by 0.5 mm of sclera) reaches, at a point's
  // elevation, past the tissue's most lateral point, the tissue there is squeezed horizontally
  // (linearly from that point to the canthus) into what is left, so the cornea never runs under it.
  double lateral = kFissureHalfWidth, medial = 0.0;
  for (const std::vector<Polar>* mesh : {&caruncle, &plica})
    for (const Polar& p : *mesh) {
      lateral = std::min(lateral, p.u);
      medial = std::max(medial, p.u);
    }
  const double axis_u = nasal * std::atan2(optical_axis.x(), optical_axis.z()),
               axis_horizontal = std::hypot(optical_axis.x(), optical_axis.z()),
               clear = std::cos(limbus_angle + 0.5 / radius);
  const auto squeeze = [&](Polar& p) {
    const double c = (clear - optical_axis.y() * std::sin(p.v)) / (std::cos(p.v) * axis_horizontal);
    if (!(c < 1.0)) return;  // this elevation lies beyond the limbus's circle
    const double limit = std::min(medial - 1e-3, axis_u + std::acos(std::max(-1.0, c)));
    if (limit > lateral) p.u = limit + (p.u - lateral) * (medial - limit) / (medial - lateral);
  };
  const auto mesh_of = [&](std::vector<Polar>& points, const char* material, double albedo) {
    MorphMesh mesh;
    mesh.name = mesh.material = material;
    mesh.albedo = albedo;
    for (Polar& p : points) {
      squeeze(p);
      mesh.positions.push_back(on_sphere(p.r, nasal * p.u, p.v));
    }
    // Fixed to the orbit: the lids' morph targets move nothing.
    mesh.target_names = {"closed", "gaze_up_30"};
    mesh.targets.assign(2, std::vector<Vec3>(mesh.positions.size(), Vec3::Zero()));
    return mesh;
  };
  std::vector<MorphMesh> out{mesh_of(caruncle, "caruncle", o.albedo)};
  // Wound outwards for a right eye; a left eye's mirror image flips them (both faces are alike).
  for (int j = 0; j < kSegments; ++j) {
    const int a = 1 + j, b = 1 + (j + 1) % kSegments;
    out[0].triangles.push_back({0, a, b});
    for (int i = 1; i < kRings; ++i) {
      out[0].triangles.push_back({a + (i - 1) * kSegments, a + i * kSegments, b + (i - 1) * kSegments});
      out[0].triangles.push_back({b + (i - 1) * kSegments, a + i * kSegments, b + i * kSegments});
    }
  }
  if (!plica.empty()) {
    out.push_back(mesh_of(plica, "plica", o.plica_albedo));
    for (int i = 0; i < kRows; ++i)
      for (int k = 0; k < kColumns; ++k) {
        const int a = i * (kColumns + 1) + k, b = a + kColumns + 1;
        out[1].triangles.push_back({a, a + 1, b});
        out[1].triangles.push_back({a + 1, b + 1, b});
      }
  }
  return out;
}

std::string EyelidOptions::validate() const {
  if (!(margin_radius > 0.0 && lid_radius > margin_radius)) return "need 0 < margin_radius < lid_radius";
  if (columns < 4 || columns > 4096 || rows < 2 || rows > 4096)
    return "columns and rows must lie within 4..4096, 2..4096";
  return {};
}

MorphMesh generate_eyelids(const EyelidOptions& o) {
  MorphMesh mesh;
  mesh.name = "eyelids";
  mesh.material = "skin";
  mesh.albedo = 0.5;
  add_lid_targets(mesh, [&](double closed, double up) { return eyelid_positions(o, closed, up); });
  // Each lid: columns × (rows + 1) quads (the margin ribbon, then the sheet), wound so that the
  // normals face outwards (+radial) on the sheet.
  const int per_column = o.rows + 3;  // ribbon inner, ribbon outer, sheet rows 0 … rows
  for (int lid = 0; lid < 2; ++lid) {
    const int base = lid * (o.columns + 1) * per_column;
    for (int c = 0; c < o.columns; ++c)
      for (int r = 0; r <= o.rows + 1; ++r) {
        if (r == 1) continue;  // the ribbon's outer edge and the sheet's first row coincide
        const int a = base + c * per_column + r, b = a + per_column;
        // Upper lid rows run upwards, lower lid rows downwards: flip the winding for the lower.
        if (lid == 0) {
          mesh.triangles.push_back({a, b, a + 1});
          mesh.triangles.push_back({a + 1, b, b + 1});
        } else {
          mesh.triangles.push_back({a, a + 1, b});
          mesh.triangles.push_back({a + 1, b + 1, b});
        }
      }
  }
  return mesh;
}

namespace {

/// Appends 4-byte values to the buffer as a new buffer view and accessor; returns the accessor.
template <class T>
int add_accessor(tinygltf::Model& model, tinygltf::Buffer& buffer, const std::vector<T>& values, int target,
                 int component, int type, size_t count) {
  static_assert(sizeof(T) == 4);
  const size_t offset = buffer.data.size();
  buffer.data.resize(offset + 4 * values.size());
  std::memcpy(buffer.data.data() + offset, values.data(), 4 * values.size());
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = offset;
  view.byteLength = 4 * values.size();
  view.target = target;
  model.bufferViews.push_back(view);
  tinygltf::Accessor acc;
  acc.bufferView = static_cast<int>(model.bufferViews.size()) - 1;
  acc.componentType = component;
  acc.count = count;
  acc.type = type;
  model.accessors.push_back(acc);
  return static_cast<int>(model.accessors.size()) - 1;
}

/// Positions (mm) as a float VEC3 accessor in metres, with the min/max glTF requires.
int add_positions(tinygltf::Model& model, tinygltf::Buffer& buffer, const std::vector<Vec3>& points) {
  std::vector<float> flat;
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (const Vec3& p : points) {
    const Vec3 m = p * kMetresPerMm;
    lo = lo.cwiseMin(m);
    hi = hi.cwiseMax(m);
    for (int k = 0; k < 3; ++k) flat.push_back(static_cast<float>(m[k]));
  }
  const int index = add_accessor(model, buffer, flat, TINYGLTF_TARGET_ARRAY_BUFFER,
                                 TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, points.size());
  model.accessors[index].minValues = {lo.x(), lo.y(), lo.z()};
  model.accessors[index].maxValues = {hi.x(), hi.y(), hi.z()};
  return index;
}

}  // namespace

void write_gltf(const std::vector<MorphMesh>& meshes, const std::string& path) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "hmdsim";
  tinygltf::Buffer buffer;
  tinygltf::Scene scene;
  for (const MorphMesh& mesh : meshes) {
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.attributes["POSITION"] = add_positions(model, buffer, mesh.positions);
    for (const auto& target : mesh.targets)
      prim.targets.push_back({{"POSITION", add_positions(model, buffer, target)}});
    std::vector<std::uint32_t> indices;
    for (const auto& t : mesh.triangles)
      for (int i : t) indices.push_back(static_cast<std::uint32_t>(i));
    prim.indices = add_accessor(model, buffer, indices, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER,
                                TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());
    tinygltf::Material material;
    material.name = mesh.material;
    material.doubleSided = true;
    material.pbrMetallicRoughness.baseColorFactor = {mesh.albedo, mesh.albedo, mesh.albedo, 1.0};
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    prim.material = static_cast<int>(model.materials.size());
    model.materials.push_back(material);
    tinygltf::Mesh m;
    m.name = mesh.name;
    m.primitives.push_back(prim);
    m.weights.assign(mesh.targets.size(), 0.0);
    tinygltf::Value::Array names;
    for (const std::string& n : mesh.target_names) names.emplace_back(n);
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(names);
    m.extras = tinygltf::Value(extras);
    tinygltf::Node node;
    node.name = mesh.name;
    node.mesh = static_cast<int>(model.meshes.size());
    model.meshes.push_back(m);
    scene.nodes.push_back(static_cast<int>(model.nodes.size()));
    model.nodes.push_back(node);
  }
  model.buffers.push_back(buffer);
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, out, true, false))
    throw InputError(path + ": cannot encode the glTF document");
  core::write_file_atomically(path, out.str());
}

namespace {

/// An accessor's VEC3 float data (metres), or an error naming it.
/// An accessor's elements: a pointer to the first and the stride, after checking (without overflow)
/// that every element of `element_size` bytes lies inside its buffer view and buffer.
const unsigned char* accessor_data(const tinygltf::Model& model, const tinygltf::Accessor& a,
                                   size_t element_size, const std::string& where, size_t& stride) {
  if (a.bufferView < 0 || a.bufferView >= static_cast<int>(model.bufferViews.size()))
    throw InputError(where + ": the accessor's buffer view " + std::to_string(a.bufferView) +
                     " does not exist");
  const tinygltf::BufferView& view = model.bufferViews[a.bufferView];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size()))
    throw InputError(where + ": the buffer view's buffer " + std::to_string(view.buffer) + " does not exist");
  const std::vector<unsigned char>& data = model.buffers[view.buffer].data;
  stride = view.byteStride ? view.byteStride : element_size;
  const bool view_fits = view.byteOffset <= data.size() && view.byteLength <= data.size() - view.byteOffset;
  const bool fits =
      a.count == 0 || (a.byteOffset <= view.byteLength && element_size <= view.byteLength - a.byteOffset &&
                       (a.count - 1) <= (view.byteLength - a.byteOffset - element_size) / stride);
  if (!view_fits || !fits || stride < element_size)
    throw InputError(where + ": the accessor runs past the end of its buffer");
  return data.data() + view.byteOffset + a.byteOffset;
}

const tinygltf::Accessor& accessor(const tinygltf::Model& model, int index, const std::string& where) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size()))
    throw InputError(where + ": no such accessor " + std::to_string(index));
  return model.accessors[index];
}

std::vector<Vec3> read_vec3s(const tinygltf::Model& model, int index, const std::string& path,
                             const std::string& what) {
  const std::string where = path + ": " + what;
  const tinygltf::Accessor& a = accessor(model, index, where);
  if (a.type != TINYGLTF_TYPE_VEC3 || a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT || a.sparse.isSparse)
    throw InputError(where + ": expected a dense float VEC3 accessor");
  size_t stride = 0;
  const unsigned char* data = accessor_data(model, a, 12, where, stride);
  std::vector<Vec3> out(a.count);
  for (size_t i = 0; i < a.count; ++i) {
    float f[3];
    std::memcpy(f, data + i * stride, 12);
    out[i] = Vec3(f[0], f[1], f[2]);  // metres
    if (!out[i].allFinite()) throw InputError(where + ": a position is not finite");
  }
  return out;
}

std::vector<int> read_indices(const tinygltf::Model& model, int index, size_t vertices,
                              const std::string& path) {
  std::vector<int> out;
  if (index < 0) {
    for (size_t i = 0; i < vertices; ++i) out.push_back(static_cast<int>(i));
    return out;
  }
  const std::string where = path + ": indices";
  const tinygltf::Accessor& a = accessor(model, index, where);
  const int size = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(a.componentType));
  if (a.type != TINYGLTF_TYPE_SCALAR || size < 1 || size > 4 ||
      a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT)
    throw InputError(where + ": expected unsigned integer scalars");
  size_t stride = 0;
  const unsigned char* data = accessor_data(model, a, static_cast<size_t>(size), where, stride);
  for (size_t i = 0; i < a.count; ++i) {
    std::uint32_t v = 0;
    std::memcpy(&v, data + i * stride, static_cast<size_t>(size));
    if (v >= vertices) throw InputError(where + ": index " + std::to_string(v) + " ≥ vertex count");
    out.push_back(static_cast<int>(v));
  }
  return out;
}

Eigen::Matrix4d node_matrix(const tinygltf::Node& n) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m(r, c) = n.matrix[c * 4 + r];  // column-major
    return m;
  }
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  if (n.translation.size() == 3) t.translate(Vec3(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4)
    t.rotate(Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]).normalized());
  if (n.scale.size() == 3) t.scale(Vec3(n.scale[0], n.scale[1], n.scale[2]));
  return t.matrix();
}

/// tinygltf's file access, confined (issue 20): only regular files are read (a FIFO would block),
/// and the files a glTF names must lie in its folder unless outside references are allowed. The
/// first refusal is kept: it is the error the user sees.
struct GltfFiles {
  std::string gltf;      ///< the glTF file, as given
  std::string refusal;   ///< an InputError's text
};

bool gltf_file_exists(const std::string& path, void*) {
  std::error_code ec;
  return std::filesystem::exists(path, ec);
}

std::string gltf_expand_path(const std::string& path, void*) { return path; }  // no ~ or $VAR expansion

bool gltf_read_file(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  GltfFiles& files = *static_cast<GltfFiles*>(user);
  try {
    if (path != files.gltf)
      if (const std::string why = core::outside_folder_reason(path, files.gltf); !why.empty())
        throw InputError(files.gltf + ": a buffer or image uri: " + why);
    const std::string bytes = core::read_file(path);
    out->assign(bytes.begin(), bytes.end());
    return true;
  } catch (const InputError& e) {
    if (files.refusal.empty()) files.refusal = e.what();
    if (err) *err += e.what();
    return false;
  }
}

bool gltf_write_file(std::string*, const std::string&, const std::vector<unsigned char>&, void*) { return false; }

/// hmdsim renders no textures: an image a glTF carries is read (confined, as any file) but never decoded,
/// so a small compressed image that claims gigapixels costs nothing.
bool gltf_skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                     void*) {
  return true;
}

}  // namespace

std::vector<TriangleMesh> load_gltf(const std::string& path, const std::map<std::string, double>& weights) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path + ": no such glTF file");
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  GltfFiles files{path, {}};
  loader.SetFsCallbacks({gltf_file_exists, gltf_expand_path, gltf_read_file, gltf_write_file, &files});
  loader.SetImageLoader(gltf_skip_image, nullptr);
  std::string err, warn;
  const bool binary = std::filesystem::path(path).extension() == ".glb";
  bool ok = false;
  try {
    ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                : loader.LoadASCIIFromFile(&model, &err, &warn, path);
  } catch (const std::exception& e) {
    // tinygltf 2.7 (Debian 12) can throw where it should report: std::out_of_range from a GLB whose
    // buffer views are missing (found by fuzzing, fuzz/corpus/gltf/glb-no-buffer-views.glb).
    err = "tinygltf failed: " + std::string(e.what());
  }
  if (!files.refusal.empty()) throw InputError(files.refusal);
  if (!ok) {
    std::string message = err.empty() ? "not a valid glTF 2.0 file" : err;
    std::replace(message.begin(), message.end(), '\n', ' ');
    if (!is_printable_text(message)) message = core::quoted(message);  // tinygltf may quote the file's bytes
    throw InputError(path + ": " + message);
  }
  std::vector<TriangleMesh> out;
  std::size_t triangles = 0;
  // A node reached twice (a cycle, or two parents) would be placed again on every path to it: the
  // copies grow exponentially with depth, so such a file is refused, as glTF 2.0 forbids it.
  std::vector<bool> placed(model.nodes.size(), false);
  const auto visit = [&](auto&& self, int node_index, const Eigen::Matrix4d& parent, int depth) -> void {
    if (node_index < 0 || node_index >= static_cast<int>(model.nodes.size()) || depth > 64)
      throw InputError(path + ": node " + std::to_string(node_index) + " does not exist or nests too deep");
    if (placed[node_index])
      throw InputError(path + ": node " + std::to_string(node_index) +
                       " is reached twice; the nodes must form trees (one parent a node, no cycle)");
    placed[node_index] = true;
    const tinygltf::Node& node = model.nodes[node_index];
    const Eigen::Matrix4d world = parent * node_matrix(node);
    if (node.mesh >= 0) {
      if (node.mesh >= static_cast<int>(model.meshes.size()))
        throw InputError(path + ": node " + std::to_string(node_index) + " names mesh " +
                         std::to_string(node.mesh) + ", which does not exist");
      const tinygltf::Mesh& mesh = model.meshes[node.mesh];
      std::vector<std::string> names;
      if (mesh.extras.Has("targetNames"))
        for (size_t i = 0; i < mesh.extras.Get("targetNames").ArrayLen(); ++i) {
          const tinygltf::Value& name = mesh.extras.Get("targetNames").Get(static_cast<int>(i));
          names.push_back(name.IsString() ? name.Get<std::string>() : std::string());
        }
      for (const tinygltf::Primitive& prim : mesh.primitives) {
        if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) continue;
        if (!prim.attributes.count("POSITION"))
          throw InputError(path + ": mesh " + mesh.name + " has no POSITION");
        TriangleMesh t;
        t.name = mesh.name.empty() ? node.name : mesh.name;
        std::vector<Vec3> p = read_vec3s(model, prim.attributes.at("POSITION"), path, t.name + " POSITION");
        for (size_t k = 0; k < prim.targets.size(); ++k) {
          double w = k < mesh.weights.size() ? mesh.weights[k] : 0.0;
          if (k < node.weights.size()) w = node.weights[k];
          if (k < names.size() && weights.count(names[k])) w = weights.at(names[k]);
          if (w == 0.0 || !prim.targets[k].count("POSITION")) continue;
          const std::vector<Vec3> d =
              read_vec3s(model, prim.targets[k].at("POSITION"), path, t.name + " target");
          if (d.size() != p.size())
            throw InputError(path + ": " + t.name + ": a morph target's size differs");
          for (size_t i = 0; i < p.size(); ++i) p[i] += w * d[i];
        }
        for (Vec3& v : p) v = (world * v.homogeneous()).head<3>() / (world(3, 3) * kMetresPerMm);
        const std::vector<int> idx = read_indices(model, prim.indices, p.size(), path);
        if (idx.size() % 3 != 0)
          throw InputError(path + ": " + t.name + ": index count is not a multiple of 3");
        triangles += idx.size() / 3;
        if (triangles > kMaxGltfTriangles)
          throw InputError(path + ": its nodes place over " + std::to_string(kMaxGltfTriangles >> 20) +
                           " Mi triangles (every node's copy of a mesh counted), more than hmdsim loads");
        for (size_t i = 0; i < idx.size(); i += 3) t.triangles.push_back({idx[i], idx[i + 1], idx[i + 2]});
        t.positions = std::move(p);
        if (prim.material >= 0) {
          if (prim.material >= static_cast<int>(model.materials.size()))
            throw InputError(path + ": mesh " + t.name + " names material " + std::to_string(prim.material) +
                             ", which does not exist");
          const tinygltf::Material& m = model.materials[prim.material];
          t.material = m.name;
          const auto& c = m.pbrMetallicRoughness.baseColorFactor;
          if (c.size() >= 3) t.albedo = std::clamp((c[0] + c[1] + c[2]) / 3.0, 0.0, 1.0);
        }
        out.push_back(std::move(t));
      }
    }
    for (int child : node.children) self(self, child, world, depth + 1);
  };
  const int scene = model.defaultScene >= 0 ? model.defaultScene : 0;
  if (model.scenes.empty()) throw InputError(path + ": the file has no scene");
  if (scene >= static_cast<int>(model.scenes.size()))
    throw InputError(path + ": the default scene does not exist");
  for (int root : model.scenes[scene].nodes) visit(visit, root, Eigen::Matrix4d::Identity(), 0);
  if (out.empty()) throw InputError(path + ": the file has no triangle mesh");
  return out;
}

}  // namespace hmd::sim
