#include "hmd/calib/glint_lut.hpp"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/random.hpp"

namespace hmd::calib {
namespace {

constexpr const char* kGlintLutFormat = "hmdsim.glint-lut/1";
constexpr const char* kGlintLutUnits =
    "offset_mm, nominal_eye_center_mm: mm, HMD frame; yaw_deg, pitch_deg: optical axis, deg; *_px: "
    "eye-camera px, centres at integers";
constexpr int kMaxDegree = 4;

/// The polynomial's degree on a grid: 4, or less when an axis has fewer than 5 nodes (degree below
/// the node count along every axis, so the fit is determined).
int degree_for(const GlintLutOptions& g) {
  const int nxy = static_cast<int>(std::lround(2 * g.half_range_xy_mm / g.step_xy_mm)) + 1;
  const int nz = static_cast<int>(std::lround(2 * g.half_range_z_mm / g.step_z_mm)) + 1;
  return std::min({kMaxDegree, nxy - 1, nz - 1});
}

int term_count(int degree) {
  return (degree + 1) * (degree + 2) * (degree + 3) / 6;  // monomials in three variables
}

/// The monomials of total degree ≤ `degree` of (x, y, z) (already scaled to about ±1).
Eigen::VectorXd monomials(const Vec3& u, int degree) {
  Eigen::VectorXd t(term_count(degree));
  int k = 0;
  for (int a = 0; a <= degree; ++a)
    for (int b = 0; a + b <= degree; ++b)
      for (int c = 0; a + b + c <= degree; ++c)
        t[k++] = std::pow(u.x(), a) * std::pow(u.y(), b) * std::pow(u.z(), c);
  return t;
}

/// The features a node is compared on: glint-ring centre x, y and diameter, px.
Vec3 feature_vector(const GlintFeatures& f) {
  return {f.glint_center_px.x(), f.glint_center_px.y(), f.glint_diameter_px};
}

/// The least-squares polynomial from (offset / half range) to the three features.
struct PolynomialModel {
  Vec3 scale;
  int degree = 0;
  Eigen::MatrixXd coefficients;  // terms × 3
  double rms_px = 0.0;
  Vec3 operator()(const Vec3& offset) const {
    return coefficients.transpose() * monomials(offset.cwiseQuotient(scale), degree);
  }
  /// d features / d offset (px per mm), central differences of 1 µm.
  Eigen::Matrix3d jacobian(const Vec3& offset) const {
    Eigen::Matrix3d j;
    for (int k = 0; k < 3; ++k) {
      Vec3 h = Vec3::Zero();
      h[k] = 1e-3;
      j.col(k) = ((*this)(offset + h) - (*this)(offset - h)) / 2e-3;
    }
    return j;
  }
};

/// Too few nodes to fit: InputError naming `where`.
void require_nodes(const GlintLut& lut, const std::string& where) {
  const int need = 2 * term_count(degree_for(lut.grid));
  if (static_cast<int>(lut.nodes.size()) < need)
    throw InputError(where + ": " + std::to_string(lut.nodes.size()) +
                     " eye positions have a characteristic gaze; the fit needs at least " +
                     std::to_string(need) + " (twice its terms)");
}

PolynomialModel fit_polynomial(const GlintLut& lut) {
  PolynomialModel m;
  m.scale = Vec3(lut.grid.half_range_xy_mm, lut.grid.half_range_xy_mm, lut.grid.half_range_z_mm);
  m.degree = degree_for(lut.grid);
  const int n = static_cast<int>(lut.nodes.size());
  Eigen::MatrixXd a(n, term_count(m.degree)), b(n, 3);
  for (int i = 0; i < n; ++i) {
    a.row(i) = monomials(lut.nodes[i].offset_mm.cwiseQuotient(m.scale), m.degree).transpose();
    b.row(i) = feature_vector(lut.nodes[i].features).transpose();
  }
  m.coefficients = a.colPivHouseholderQr().solve(b);
  m.rms_px = std::sqrt((a * m.coefficients - b).squaredNorm() / n);
  return m;
}

nlohmann::json vec_json(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

}  // namespace

namespace {

/// A table node's features for the scene's eye at its characteristic gaze: the labels', or measured
/// on a render at `spp` > 0.
std::optional<GlintFeatures> node_features(const sim::Scene& scene, const CharacteristicGaze& gaze, int spp) {
  if (spp <= 0) return gaze.features;
  return rendered_glint_features(posed(without_eyelids(scene), gaze.rotation), spp);
}

}  // namespace

std::string GlintLutOptions::validate() const {
  if (!(half_range_xy_mm > 0.0 && half_range_z_mm > 0.0)) return "the ranges must be > 0 mm";
  if (!(step_xy_mm > 0.0 && step_z_mm > 0.0)) return "the steps must be > 0 mm";
  const double nx = 2 * half_range_xy_mm / step_xy_mm, nz = 2 * half_range_z_mm / step_z_mm;
  if (std::abs(nx - std::round(nx)) > 1e-9 || std::abs(nz - std::round(nz)) > 1e-9)
    return "each range must be a whole number of steps";
  if (nx < 2 || nz < 2) return "each axis needs at least 3 nodes (the polynomial needs them)";
  if ((nx + 1) * (nx + 1) * (nz + 1) > 5000) return "more than 5000 nodes";
  if (render_spp < 0 || render_spp > 256) return "render_spp must be 0 (labels) to 256";
  return "";
}

GlintLut build_glint_lut(const sim::Scene& scene, std::uint64_t headset_hash, const GlintLutOptions& options,
                         const std::function<void(int, int)>& progress) {
  if (const std::string why = options.validate(); !why.empty()) throw InputError("glint LUT: " + why);
  GlintLut lut;
  lut.headset_hash = headset_hash;
  lut.nominal_eye_center_mm = scene.eye.center_in_hmd;
  lut.grid = options;
  const int nxy = static_cast<int>(std::lround(2 * options.half_range_xy_mm / options.step_xy_mm)) + 1;
  const int nz = static_cast<int>(std::lround(2 * options.half_range_z_mm / options.step_z_mm)) + 1;
  const int total = nxy * nxy * nz;
  int done = 0;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < nxy; ++j)
      for (int i = 0; i < nxy; ++i) {
        const Vec3 offset(-options.half_range_xy_mm + i * options.step_xy_mm,
                          -options.half_range_xy_mm + j * options.step_xy_mm,
                          -options.half_range_z_mm + k * options.step_z_mm);
        sim::Scene s = scene;
        s.eye.center_in_hmd += offset;
        const std::string at = "offset " + core::format_number(offset.x()) + ", " +
                               core::format_number(offset.y()) + ", " + core::format_number(offset.z()) +
                               " mm: ";
        const std::optional<CharacteristicGaze> g = characteristic_gaze(s);
        const std::optional<GlintFeatures> f = g ? node_features(s, *g, options.render_spp) : std::nullopt;
        if (f)
          lut.nodes.push_back({offset, g->rotation, *f});
        else
          lut.dropped.push_back(at + (g ? "the rendered glints do not form a ring"
                                        : "no gaze rings the pupil with five or more glints"));
        if (progress) progress(++done, total);
      }
  require_nodes(lut, "glint LUT (" + std::to_string(total) + " positions tried)");
  return lut;
}

std::string encode_glint_lut(const GlintLut& lut) {
  char hash[17];
  std::snprintf(hash, sizeof hash, "%016" PRIx64, lut.headset_hash);
  nlohmann::json nodes = nlohmann::json::array();
  for (const GlintLutNode& n : lut.nodes)
    nodes.push_back({{"offset_mm", vec_json(n.offset_mm)},
                     {"yaw_deg", n.rotation.yaw_deg},
                     {"pitch_deg", n.rotation.pitch_deg},
                     {"glint_center_px", vec_json(n.features.glint_center_px)},
                     {"glint_diameter_px", n.features.glint_diameter_px},
                     {"pupil_center_px", vec_json(n.features.pupil_center_px)},
                     {"glints", n.features.glints}});
  const nlohmann::json doc = {{"format", kGlintLutFormat},
                              {"units", kGlintLutUnits},
                              {"headset_hash", hash},
                              {"nominal_eye_center_mm", vec_json(lut.nominal_eye_center_mm)},
                              {"grid",
                               {{"half_range_xy_mm", lut.grid.half_range_xy_mm},
                                {"half_range_z_mm", lut.grid.half_range_z_mm},
                                {"step_xy_mm", lut.grid.step_xy_mm},
                                {"step_z_mm", lut.grid.step_z_mm},
                                {"render_spp", lut.grid.render_spp}}},
                              {"nodes", nodes},
                              {"dropped", lut.dropped}};
  return doc.dump(1) + "\n";
}

GlintLut read_glint_lut(const std::string& path, std::optional<std::uint64_t> expected_hash) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  core::ObjectReader r(doc, "");
  if (r.string("format") != kGlintLutFormat)
    r.fail("format", std::string("expected \"") + kGlintLutFormat + "\"");
  if (r.string("units") != kGlintLutUnits)
    r.fail("units", std::string("version 1 means \"") + kGlintLutUnits + "\"");
  GlintLut lut;
  const std::string hash = r.string("headset_hash");
  char* end = nullptr;
  lut.headset_hash = std::strtoull(hash.c_str(), &end, 16);
  if (hash.size() != 16 || *end != '\0') r.fail("headset_hash", "expected 16 hexadecimal digits");
  if (expected_hash && *expected_hash != lut.headset_hash) {
    char want[17];
    std::snprintf(want, sizeof want, "%016" PRIx64, *expected_hash);
    r.fail("headset_hash", "built for headset " + hash + ", not for this headset (" + want + ")");
  }
  const auto vec = [&](core::ObjectReader& o, const std::string& key, int n) {
    const std::vector<double> v = o.numbers(key);
    if (static_cast<int>(v.size()) != n) o.fail(key, "expected " + std::to_string(n) + " numbers");
    return v;
  };
  const std::vector<double> c = vec(r, "nominal_eye_center_mm", 3);
  lut.nominal_eye_center_mm = Vec3(c[0], c[1], c[2]);
  r.value("grid");
  core::ObjectReader g(doc, r.child("grid"));
  lut.grid.half_range_xy_mm = g.number("half_range_xy_mm");
  lut.grid.half_range_z_mm = g.number("half_range_z_mm");
  lut.grid.step_xy_mm = g.number("step_xy_mm");
  lut.grid.step_z_mm = g.number("step_z_mm");
  lut.grid.render_spp = g.integer_or("render_spp", 0);
  g.finish();
  if (const std::string why = lut.grid.validate(); !why.empty()) g.fail("step_xy_mm", why);
  const nlohmann::json& nodes = r.value("nodes");
  if (!nodes.is_array()) r.fail("nodes", "expected an array of nodes");
  for (size_t i = 0; i < nodes.size(); ++i) {
    core::ObjectReader n(doc, r.child("nodes") + "/" + std::to_string(i));
    GlintLutNode node;
    const std::vector<double> o = vec(n, "offset_mm", 3), gc = vec(n, "glint_center_px", 2),
                              pc = vec(n, "pupil_center_px", 2);
    node.offset_mm = Vec3(o[0], o[1], o[2]);
    node.rotation = {n.number("yaw_deg"), n.number("pitch_deg")};
    node.features.glint_center_px = Vec2(gc[0], gc[1]);
    node.features.glint_diameter_px = n.number("glint_diameter_px");
    node.features.pupil_center_px = Vec2(pc[0], pc[1]);
    node.features.glints = n.integer_or("glints", 0);
    n.finish();
    if (!(node.features.glint_diameter_px > 0.0)) n.fail("glint_diameter_px", "must be > 0");
    if (std::abs(o[0]) > lut.grid.half_range_xy_mm + 1e-9 ||
        std::abs(o[1]) > lut.grid.half_range_xy_mm + 1e-9 || std::abs(o[2]) > lut.grid.half_range_z_mm + 1e-9)
      n.fail("offset_mm", "outside the grid");
    lut.nodes.push_back(node);
  }
  const int need = 2 * term_count(degree_for(lut.grid));
  if (static_cast<int>(lut.nodes.size()) < need)
    r.fail("nodes", "expected at least " + std::to_string(need) + " nodes for its grid");
  const nlohmann::json& dropped = r.value("dropped");
  if (!dropped.is_array()) r.fail("dropped", "expected an array of strings");
  for (const nlohmann::json& d : dropped) {
    if (!d.is_string()) r.fail("dropped", "expected an array of strings");
    lut.dropped.push_back(d.get<std::string>());
  }
  r.finish();
  return lut;
}

GlintLutCheck check_glint_lut(const sim::Scene& scene, const GlintLut& lut, int count, std::uint64_t seed) {
  GlintLutCheck out;
  core::Rng rng(seed, 0x676c696e74ull);  // key: "glint"
  std::vector<double> errors;
  for (int i = 0; i < count; ++i) {
    const Vec3 offset(lut.grid.half_range_xy_mm * (2 * rng.uniform() - 1),
                      lut.grid.half_range_xy_mm * (2 * rng.uniform() - 1),
                      lut.grid.half_range_z_mm * (2 * rng.uniform() - 1));
    sim::Scene s = scene;
    s.eye.center_in_hmd = lut.nominal_eye_center_mm + offset;
    const std::optional<CharacteristicGaze> g = characteristic_gaze(s);
    const std::optional<GlintFeatures> f = g ? node_features(s, *g, lut.grid.render_spp) : std::nullopt;
    if (!f) {
      ++out.untraceable;
      continue;
    }
    const EyeLocation loc = locate_eye(lut, *f, scene);
    const double e = (loc.eye_center_mm - s.eye.center_in_hmd).norm();
    errors.push_back(e);
    out.max_z_mm = std::max(out.max_z_mm, std::abs(loc.eye_center_mm.z() - s.eye.center_in_hmd.z()));
  }
  std::sort(errors.begin(), errors.end());
  out.checked = static_cast<int>(errors.size());
  if (!errors.empty()) {
    out.median_mm = errors[errors.size() / 2];
    out.max_mm = errors.back();
  }
  return out;
}

double eye_to_lens_distance(const sim::Scene& headset, const Vec3& eye_center_mm) {
  const Vec3 axis = headset.lens.hmd_from_lens.linear().col(2);  // towards the display
  return (eye_center_mm - headset.lens.hmd_from_lens.translation()).dot(-axis) - headset.eye.apex_distance;
}

EyeLocation locate_eye(const GlintLut& lut, const GlintFeatures& measured, const sim::Scene& headset) {
  const PolynomialModel model = fit_polynomial(lut);
  const Vec3 want = feature_vector(measured);
  // Start at the node whose features are nearest, then Gauss–Newton (central differences, 1 µm).
  Vec3 x = lut.nodes[0].offset_mm;
  double best = 1e300;
  for (const GlintLutNode& n : lut.nodes)
    if (const double d = (feature_vector(n.features) - want).norm(); d < best) {
      best = d;
      x = n.offset_mm;
    }
  // Steps of at most one grid step, kept within the grid and half a step beyond (a polynomial has
  // spurious roots far outside the nodes it was fitted to).
  const Vec3 bound = model.scale + 0.5 * Vec3(lut.grid.step_xy_mm, lut.grid.step_xy_mm, lut.grid.step_z_mm);
  const double max_step = std::min(lut.grid.step_xy_mm, lut.grid.step_z_mm);
  for (int iteration = 0; iteration < 100; ++iteration) {
    const Vec3 r = model(x) - want;
    Vec3 step = -model.jacobian(x).fullPivLu().solve(r);
    if (!step.allFinite()) throw InputError("glint LUT: its features do not determine the eye position");
    if (step.norm() > max_step) step *= max_step / step.norm();
    x = (x + step).cwiseMax(-bound).cwiseMin(bound);
    if (step.norm() < 1e-9) break;
  }
  EyeLocation out;
  const Eigen::Matrix3d j = model.jacobian(x);
  const double n = std::max(1, measured.ring_glints);
  const double sc = measured.ring_rms_px * std::sqrt(2.0 / n), sd = 2.0 * measured.ring_rms_px / std::sqrt(n);
  const Vec3 var = Vec3(sc * sc, sc * sc, sd * sd) + Vec3::Constant(model.rms_px * model.rms_px);
  const Eigen::Matrix3d inverse = j.inverse();
  const Eigen::Matrix3d cov = inverse * var.asDiagonal() * inverse.transpose();
  out.eye_center_sd_mm = cov.diagonal().cwiseSqrt();
  const Vec3 axis = headset.lens.hmd_from_lens.linear().col(2);
  out.eye_to_lens_sd_mm = std::sqrt(axis.dot(cov * axis));
  out.eye_center_mm = lut.nominal_eye_center_mm + x;
  out.eye_to_lens_mm = eye_to_lens_distance(headset, out.eye_center_mm);
  out.feature_residual_px = (model(x) - want).norm();
  out.model_rms_px = model.rms_px;
  out.inside = std::abs(x.x()) <= lut.grid.half_range_xy_mm && std::abs(x.y()) <= lut.grid.half_range_xy_mm &&
               std::abs(x.z()) <= lut.grid.half_range_z_mm;
  return out;
}


}  // namespace hmd::calib
