#include "hmd/sim/scene_file.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <sstream>

#include "hmd/core/image_io.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/sim/system_file.hpp"

namespace hmd::sim {
namespace {

namespace fs = std::filesystem;

constexpr double kDeg = std::numbers::pi / 180.0;

/// An object's `seed` (default 1; a whole number ≥ 0).
std::uint64_t read_seed(core::ObjectReader& r) {
  const int seed = r.integer_or("seed", 1);
  if (seed < 0) r.fail("seed", "seed must be ≥ 0");
  return static_cast<std::uint64_t>(seed);
}

/// The eye's lid meshes at its openness and pitch: closed by the "closed" morph target, following
/// vertical gaze by "gaze_up_30" (per 30°) in proportion to the openness (a closed lid stays closed
/// whatever the gaze).
std::vector<TriangleMesh> blended_eyelids(const Eye& eye) {
  std::vector<TriangleMesh> lids =
      load_gltf(eye.eyelids_file, {{"closed", 1.0 - eye.eyelid_openness},
                                   {"gaze_up_30", eye.eyelid_openness * eye.pitch / (30.0 * kDeg)}});
  // glTF blends morph targets linearly, which pulls a vertex on the lid sphere inside it along the
  // chord (by about 0.5 mm half way between open and closed), so a half-closed lid dipped into the
  // cornea, which showed through it above the margin. Every vertex goes back to its rest distance
  // from the eye centre, so that blends move along the sphere.
  const std::vector<TriangleMesh> rest = load_gltf(eye.eyelids_file, {{"closed", 0.0}, {"gaze_up_30", 0.0}});
  const auto keep_rest_distance = [](Vec3& p, const Vec3& at_rest) {
    if (p.norm() > 0.0) p *= at_rest.norm() / p.norm();
  };
  for (size_t m = 0; m < lids.size() && m < rest.size(); ++m)
    for (size_t i = 0; i < lids[m].positions.size() && i < rest[m].positions.size(); ++i)
      keep_rest_distance(lids[m].positions[i], rest[m].positions[i]);
  // Generated meshes (procedural lashes, which replace the file's, the tear menisci, the caruncle and
  // plica), blended as
  // glTF blends its targets.
  const double weights[2] = {1.0 - eye.eyelid_openness, eye.eyelid_openness * eye.pitch / (30.0 * kDeg)};
  const auto blend = [&](const MorphMesh& morph) {
    TriangleMesh mesh{morph.name, morph.material, morph.positions, morph.triangles, morph.albedo};
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
      for (int t = 0; t < 2; ++t) mesh.positions[i] += weights[t] * morph.targets[t][i];
      keep_rest_distance(mesh.positions[i], morph.positions[i]);
    }
    return mesh;
  };
  if (eye.lashes) {
    std::erase_if(lids, [](const TriangleMesh& m) { return m.material == "lashes"; });
    lids.push_back(blend(generate_lashes({}, *eye.lashes)));
  }
  if (eye.tear_meniscus_mm > 0.0)
    lids.push_back(blend(generate_tear_meniscus({}, eye.tear_meniscus_mm, eye.eyeball_radius)));
  if (eye.caruncle) {
    const Vec3 axis = (eye.hmd_from_orbit().inverse() * eye.hmd_from_eye()).linear() * Vec3::UnitZ();
    const double limbus = std::asin(std::min(1.0, eye.iris_radius / eye.eyeball_radius));
    for (const MorphMesh& m :
         generate_caruncle(*eye.caruncle, eye.eyeball_radius, eye.side == "left" ? -1.0 : 1.0, axis, limbus))
      lids.push_back(blend(m));
  }
  return lids;
}

/// The scene's `eye.lashes` object (docs/scene-format.md).
LashOptions read_lashes(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  LashOptions l;
  l.upper_count = r.integer_or("upper_count", l.upper_count);
  l.lower_count = r.integer_or("lower_count", l.lower_count);
  for (const auto& [key, field] : std::initializer_list<std::pair<const char*, double LashOptions::*>>{
           {"density", &LashOptions::density},
           {"upper_length_mm", &LashOptions::upper_length_mm},
           {"lower_length_mm", &LashOptions::lower_length_mm},
           {"canthal_length", &LashOptions::canthal_length},
           {"length_spread", &LashOptions::length_spread},
           {"curl_deg", &LashOptions::curl_deg},
           {"angle_spread_deg", &LashOptions::angle_spread_deg},
           {"root_jitter", &LashOptions::root_jitter},
           {"clumping", &LashOptions::clumping},
           {"thickness_mm", &LashOptions::thickness_mm},
           {"reflectance", &LashOptions::reflectance},
           {"mascara", &LashOptions::mascara}})
    l.*field = r.number_or(key, l.*field);
  l.gloss = r.number_or("gloss", l.mascara);
  l.seed = read_seed(r);
  if (const std::string why = l.validate(); !why.empty()) {
    const std::string field = why.substr(0, why.find(' '));
    if (r.has(field)) r.fail(field, why);
    doc.fail(pointer, why);
  }
  r.finish();
  return l;
}

/// The scene's `eye.caruncle` object (docs/scene-format.md).
CaruncleOptions read_caruncle(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  CaruncleOptions c;
  for (const auto& [key, field] : std::initializer_list<std::pair<const char*, double CaruncleOptions::*>>{
           {"width_mm", &CaruncleOptions::width_mm},
           {"height_mm", &CaruncleOptions::height_mm},
           {"elevation_mm", &CaruncleOptions::elevation_mm},
           {"albedo", &CaruncleOptions::albedo},
           {"plica_width_mm", &CaruncleOptions::plica_width_mm},
           {"plica_albedo", &CaruncleOptions::plica_albedo}})
    c.*field = r.number_or(key, c.*field);
  c.seed = read_seed(r);
  if (const std::string why = c.validate(); !why.empty()) r.fail(why.substr(0, why.find(' ')), why);
  r.finish();
  return c;
}

/// Spectacle lens materials by name: n_d and Abbe number V_d from the makers' data sheets.
struct SpectacleMaterial {
  const char* name;
  double index_d, abbe;
};
constexpr SpectacleMaterial kSpectacleMaterials[] = {{"cr39", 1.498, 58.0},          {"trivex", 1.532, 45.0},
                                                     {"polycarbonate", 1.586, 30.0}, {"mr8", 1.597, 41.0},
                                                     {"mr7", 1.665, 32.0},           {"mr174", 1.74, 33.0}};

/// The scene's `eye.spectacles` object (docs/scene-format.md).
Spectacles read_spectacles(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  Spectacles s;
  s.sphere_d = r.number_or("sphere_d", 0.0);
  s.cylinder_d = r.number_or("cylinder_d", 0.0);
  s.axis = r.number_or("axis_deg", 0.0) * kDeg;
  if (r.has("material")) {
    const std::string name = r.string("material");
    std::string known;
    const SpectacleMaterial* found = nullptr;
    for (const SpectacleMaterial& m : kSpectacleMaterials) {
      known += std::string(known.empty() ? "" : ", ") + m.name;
      if (name == m.name) found = &m;
    }
    if (!found)
      r.fail("material", "unknown spectacle material " + core::quoted(name) + " (known: " + known + ")");
    if (r.has("index_d") || r.has("abbe"))
      r.fail("material", "give either material or index_d and abbe, not both");
    s.index_d = found->index_d;
    s.abbe = found->abbe;
  }
  s.index_d = r.number_or("index_d", s.index_d);
  s.abbe = r.number_or("abbe", s.abbe);
  s.base_curve_d = r.has("base_curve_d") ? r.number("base_curve_d") : s.base_curve_d;
  s.center_thickness_mm =
      r.has("center_thickness_mm") ? r.number("center_thickness_mm") : s.center_thickness_mm;
  s.diameter_mm = r.number_or("diameter_mm", s.diameter_mm);
  s.vertex_distance_mm = r.number_or("vertex_distance_mm", s.vertex_distance_mm);
  s.pantoscopic_tilt = r.number_or("pantoscopic_tilt_deg", s.pantoscopic_tilt / kDeg) * kDeg;
  if (r.has("decentre_mm")) {
    const std::vector<double> d = r.numbers("decentre_mm");
    if (d.size() != 2) r.fail("decentre_mm", "expected 2 numbers [x, y]");
    s.decentre_x_mm = d[0];
    s.decentre_y_mm = d[1];
  }
  if (r.has("coating")) {
    const nlohmann::json& c = r.value("coating");
    if (c.is_string()) {
      s.coating_name = c.get<std::string>();
      const std::optional<optics::ThinFilmStack> named = named_coating(s.coating_name);
      if (!named) r.fail("coating", std::string("coating must be ") + kCoatingNames + " or a list of layers");
      s.coating = *named;
    } else if (c.is_array()) {
      s.coating_name = "custom";
      s.coating = {};
      for (size_t i = 0; i < c.size(); ++i) {
        core::ObjectReader layer(doc, r.child("coating") + "/" + std::to_string(i));
        s.coating.layers.push_back({layer.number("index"), layer.number("thickness_nm")});
        layer.finish();
      }
    } else {
      r.fail("coating",
             std::string("coating must be ") + kCoatingNames +
                 " or a list of layers [{\"index\": n, \"thickness_nm\": d}, …] from the air side, found " +
                 core::describe_type(c));
    }
  }
  s.frame_width_mm = r.number_or("frame_width_mm", s.frame_width_mm);
  s.frame_albedo = r.number_or("frame_albedo", s.frame_albedo);
  if (const std::string why = s.validate(); !why.empty()) {
    const std::string field = why.substr(0, why.find_first_of(" :"));  // the rule names its key first
    if (r.has(field)) r.fail(field, why.starts_with(field + ": ") ? why.substr(field.size() + 2) : why);
    doc.fail(pointer, why);
  }
  r.finish();
  return s;
}

Vec3 read_vec3(core::ObjectReader& r, const std::string& key) {
  const std::vector<double> v = r.numbers(key);
  if (v.size() != 3) r.fail(key, "expected 3 numbers [x, y, z]");
  return Vec3(v[0], v[1], v[2]);
}

double positive(core::ObjectReader& r, const std::string& key, double fallback) {
  const double x = r.number_or(key, fallback);
  if (!(x > 0.0)) r.fail(key, key + " must be > 0");
  return x;
}

/// `resolution_px`: [width, height], whole pixels from 1 to 16384.
std::array<int, 2> read_resolution(core::ObjectReader& r) {
  const std::vector<double> res = r.numbers("resolution_px");
  if (res.size() != 2 || res[0] < 1 || res[1] < 1 || res[0] > 16384 || res[1] > 16384 ||
      res[0] != std::floor(res[0]) || res[1] != std::floor(res[1]))
    r.fail("resolution_px", "expected [width, height], whole numbers of pixels from 1 to 16384");
  return {static_cast<int>(res[0]), static_cast<int>(res[1])};
}

double fraction(core::ObjectReader& r, const std::string& key, double fallback) {
  const double x = r.number_or(key, fallback);
  if (!(x >= 0.0 && x <= 1.0)) r.fail(key, key + " must lie within [0, 1]");
  return x;
}

double angle_deg(core::ObjectReader& r, const std::string& key, double fallback_deg, double limit_deg) {
  const double x = r.number_or(key, fallback_deg);
  if (std::abs(x) > limit_deg) r.fail(key, key + " must lie within ±" + core::format_number(limit_deg));
  return x * kDeg;
}

/// The file `key` names, relative to the scene file; fails naming the field unless it exists.
std::string relative_file(const core::JsonDocument& doc, core::ObjectReader& r, const std::string& key,
                          const std::string& kind) {
  const std::filesystem::path base = std::filesystem::path(doc.file()).parent_path();
  const std::string file = (base / r.string(key)).lexically_normal().string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    r.fail(key, kind + " " + core::quoted(file) + " does not exist");
  return file;
}

/// A system file named relative to the scene file.
optics::System load_relative_system(const core::JsonDocument& doc, core::ObjectReader& r, const std::string& key,
                                    std::string& resolved) {
  resolved = relative_file(doc, r, key, "system file");
  return load_system_file(resolved);
}

/// When the object has `key`, replaces every use of the medium that follows surface `surface` of
/// the system (the cornea's, the aqueous', the lens glass) with the medium the key gives.
void override_medium(const core::JsonDocument& doc, core::ObjectReader& r, const std::string& key, optics::System& system,
                     size_t surface) {
  if (!r.has(key)) return;
  r.value(key);
  const std::string original = system.surfaces.at(surface).medium_after.name;
  const optics::Medium medium = read_medium(doc, r.child(key));
  for (optics::SystemSurface& s : system.surfaces)
    if (s.medium_after.name == original) s.medium_after = medium;
}

/// The cornea's shape from the scene: radii, the anterior conic constant and the central thickness
/// replace the system's (either surface becomes a conic), then must not cross over the posterior
/// surface's aperture.
void override_cornea(core::ObjectReader& r, optics::System& system) {
  optics::SystemSurface& front = system.surfaces[0];
  optics::SystemSurface& back = system.surfaces[1];
  const auto conic_of = [](const optics::Shape& shape) {
    const auto* c = std::get_if<optics::Conic>(&shape);
    return c ? c->conic : 0.0;
  };
  const auto radius = [&](const std::string& key, const optics::SystemSurface& surface) {
    const double c = optics::vertex_curvature(surface.surface.shape);
    const double value = r.number_or(key, c != 0.0 ? 1.0 / c : 0.0);
    if (!(std::abs(value) >= 1.0 && std::abs(value) <= 100.0))
      r.fail(key, key + " must lie within 1 … 100 mm");
    return value;
  };
  if (r.has("cornea_anterior_radius_mm") || r.has("cornea_conic")) {
    const double radius_mm = radius("cornea_anterior_radius_mm", front);
    const double k = r.number_or("cornea_conic", conic_of(front.surface.shape));
    if (!(k > -5.0 && k < 5.0)) r.fail("cornea_conic", "cornea_conic must lie within (−5, 5)");
    front.surface.shape = optics::Conic{1.0 / radius_mm, k};
    if (optics::sag_domain_radius(front.surface.shape) <=
        optics::aperture_outer_radius(front.surface.aperture))
      r.fail("cornea_conic", "the cornea's sag is undefined inside its aperture with this radius and conic");
  }
  if (r.has("cornea_posterior_radius_mm")) {
    const double radius_mm = radius("cornea_posterior_radius_mm", back);
    back.surface.shape = optics::Conic{1.0 / radius_mm, conic_of(back.surface.shape)};
    if (optics::sag_domain_radius(back.surface.shape) <= optics::aperture_outer_radius(back.surface.aperture))
      r.fail("cornea_posterior_radius_mm", "the posterior cornea's sag is undefined inside its aperture");
  }
  if (r.has("cornea_thickness_mm")) front.thickness = positive(r, "cornea_thickness_mm", front.thickness);
  const double r_max = optics::aperture_outer_radius(back.surface.aperture);
  for (int k = 0; k <= 64; ++k) {
    const double rr = r_max * k / 64.0;
    const double gap = front.thickness + optics::sag(back.surface.shape, rr * rr) -
                       optics::sag(front.surface.shape, rr * rr);
    if (!(gap > 0.0))
      r.fail(r.has("cornea_thickness_mm") ? "cornea_thickness_mm" : "cornea_posterior_radius_mm",
             "the cornea's surfaces cross at r = " + core::format_number(rr) + " mm (thickness " +
                 core::format_number(gap) + " mm)");
  }
}

Eye read_eye(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  Eye eye;
  eye.optics = load_relative_system(doc, r, "system", eye.system_file);
  if (eye.optics.stop_index() < 0 || eye.optics.surfaces.size() < 3)
    r.fail("system",
           "an eye system needs the cornea's two surfaces and a surface marked \"stop\" (the pupil)");
  eye.side = r.string_or("side", "right");
  if (eye.side != "right" && eye.side != "left") r.fail("side", "side must be \"left\" or \"right\"");
  eye.center_in_hmd = read_vec3(r, "center_mm");
  eye.apex_distance = positive(r, "apex_distance_mm", 13.5);
  eye.eyeball_radius = positive(r, "eyeball_radius_mm", 12.0);
  if (eye.apex_distance > eye.eyeball_radius + 5.0 || eye.apex_distance < eye.eyeball_radius - 2.0)
    r.fail("apex_distance_mm",
           "apex_distance_mm must lie within [eyeball_radius − 2, eyeball_radius + 5] mm");
  eye.yaw = angle_deg(r, "yaw_deg", 0.0, 60.0);
  eye.pitch = angle_deg(r, "pitch_deg", 0.0, 60.0);
  eye.torsion = angle_deg(r, "torsion_deg", 0.0, 30.0);
  // Saccades peak near 700°/s: 1000°/s bounds any eye.
  eye.yaw_velocity = angle_deg(r, "yaw_velocity_deg_s", 0.0, 1000.0);
  eye.pitch_velocity = angle_deg(r, "pitch_velocity_deg_s", 0.0, 1000.0);
  eye.kappa_horizontal = angle_deg(r, "kappa_horizontal_deg", 5.0, 15.0);
  eye.kappa_vertical = angle_deg(r, "kappa_vertical_deg", 1.5, 15.0);
  eye.iris_radius = positive(r, "iris_radius_mm", 6.0);
  const double pupil_diameter = positive(r, "pupil_diameter_mm", 4.0);
  eye.pupil_radius = 0.5 * pupil_diameter;
  if (eye.pupil_radius >= eye.iris_radius)
    r.fail("pupil_diameter_mm", "the pupil (" + core::format_number(pupil_diameter) +
                                    " mm) must be smaller than the iris (" +
                                    core::format_number(2 * eye.iris_radius) + " mm)");
  override_cornea(r, eye.optics);
  // The pupil is the eye system's aperture stop.
  eye.optics.surfaces[eye.optics.stop_index()].surface.aperture = optics::CircularAperture{eye.pupil_radius};
  eye.iris_albedo = fraction(r, "iris_albedo", eye.iris_albedo);
  eye.iris_texture_contrast = fraction(r, "iris_texture_contrast", eye.iris_texture_contrast);
  eye.iris_crypts = fraction(r, "iris_crypts", 0.0);
  eye.iris_furrows = fraction(r, "iris_furrows", 0.0);
  eye.iris_spots = fraction(r, "iris_spots", 0.0);
  const int pattern_seed = r.integer_or("iris_pattern_seed", 1);
  if (pattern_seed < 0) r.fail("iris_pattern_seed", "iris_pattern_seed must be ≥ 0");
  eye.iris_pattern_seed = static_cast<std::uint64_t>(pattern_seed);
  eye.sclera_albedo = fraction(r, "sclera_albedo", eye.sclera_albedo);
  eye.sclera_vessels = fraction(r, "sclera_vessels", 0.0);
  eye.eyelid_openness = fraction(r, "eyelid_openness", 1.0);
  eye.retina_retroreflectance = fraction(r, "retina_retroreflectance", 0.0);
  eye.retro_lobe = angle_deg(r, "retro_lobe_deg", 2.0, 60.0);
  if (!(eye.retro_lobe >= 0.1 * kDeg)) r.fail("retro_lobe_deg", "retro_lobe_deg must lie within [0.1, 60]");
  if (r.has("lashes")) {
    if (!r.has("eyelids")) r.fail("lashes", "lashes need eyelids (the lashes grow on the generated lids' margins)");
    r.value("lashes");
    eye.lashes = read_lashes(doc, r.child("lashes"));
  }
  if (r.has("caruncle")) {
    if (!r.has("eyelids"))
      r.fail("caruncle", "a caruncle needs eyelids (it sits in the generated lids' medial canthus)");
    r.value("caruncle");
    eye.caruncle = read_caruncle(doc, r.child("caruncle"));
  }
  if (r.has("spectacles")) {
    r.value("spectacles");
    eye.spectacles = read_spectacles(doc, r.child("spectacles"));
  }
  eye.tear_meniscus_mm = r.number_or("tear_meniscus_mm", 0.0);
  if (!(eye.tear_meniscus_mm >= 0.0 && eye.tear_meniscus_mm <= 1.0))
    r.fail("tear_meniscus_mm", "tear_meniscus_mm must lie within [0, 1] mm (0: none; 0.2–0.4 typical)");
  if (eye.tear_meniscus_mm > 0.0 && !r.has("eyelids"))
    r.fail("tear_meniscus_mm", "a tear meniscus needs eyelids (it lines the generated lids' margins)");
  if (r.has("eyelids")) {
    eye.eyelids_file = relative_file(doc, r, "eyelids", "glTF file");
    eye.eyelids = blended_eyelids(eye);
  }
  if (r.has("skin_albedo")) {
    const double skin_albedo = fraction(r, "skin_albedo", 0.5);
    for (TriangleMesh& m : eye.eyelids)
      if (m.material != "lashes") m.albedo = skin_albedo;
  }
  eye.skin_texture.contrast = fraction(r, "skin_texture_contrast", 0.0);
  eye.skin_texture.relief = r.number_or("skin_relief", 0.0);
  if (!(eye.skin_texture.relief >= 0.0 && eye.skin_texture.relief <= 3.0))
    r.fail("skin_relief", "skin_relief must lie within [0, 3] (1: pores 20 µm, wrinkles 30 µm deep)");
  const int skin_seed = r.integer_or("skin_texture_seed", 1);
  if (skin_seed < 0) r.fail("skin_texture_seed", "skin_texture_seed must be ≥ 0");
  eye.skin_texture.seed = static_cast<std::uint64_t>(skin_seed);
  const double bounce_rays = r.number_or("skin_bounce_rays", 0.0);
  if (!(bounce_rays >= 0.0 && bounce_rays <= 1024.0 && bounce_rays == std::floor(bounce_rays)))
    r.fail("skin_bounce_rays", "skin_bounce_rays must be a whole number within 0..1024 (0: no diffuse bounce)");
  eye.skin_bounce_rays = static_cast<int>(bounce_rays);
  if (!eye.sclera_junction_radius())
    r.fail("apex_distance_mm",
           "the anterior cornea does not meet the eyeball sphere (apex " + core::format_number(eye.apex_distance) +
               " mm from the centre, eyeball radius " + core::format_number(eye.eyeball_radius) +
               " mm): the apex must lie outside the sphere and the cornea curve back into it");
  override_medium(doc, r, "aqueous_medium", eye.optics, 1);
  override_medium(doc, r, "cornea_medium", eye.optics, 0);
  // Behind the pupil: the crystalline lens (stop, lens front, lens back, retina) and the vitreous in
  // front of the retina.
  const size_t stop = static_cast<size_t>(eye.optics.stop_index());
  if (r.has("lens_medium") && eye.optics.surfaces.size() < stop + 4)
    r.fail("lens_medium",
           "this eye has no crystalline lens (no two surfaces between the pupil and the retina)");
  if (eye.optics.surfaces.size() >= stop + 4) override_medium(doc, r, "lens_medium", eye.optics, stop + 1);
  if (eye.optics.surfaces.size() >= stop + 2)
    override_medium(doc, r, "vitreous_medium", eye.optics, eye.optics.surfaces.size() - 2);
  r.finish();
  return eye;
}

Lens read_lens(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  Lens lens;
  lens.optics = load_relative_system(doc, r, "system", lens.system_file);
  // The lens system runs from its eye-side vertex towards the display: its +z is the HMD's −z.
  const Vec3 vertex = read_vec3(r, "eye_side_vertex_mm");
  const double yaw = angle_deg(r, "yaw_deg", 0.0, 30.0), pitch = angle_deg(r, "pitch_deg", 0.0, 30.0);
  lens.hmd_from_lens = optics::pose_from_yaw_pitch_roll(vertex, std::numbers::pi + yaw, pitch, 0.0);
  override_medium(doc, r, "medium", lens.optics, 0);
  // A glass batch's deviation from its data: added to the glass's index at every wavelength.
  const double ior_offset = r.number_or("ior_offset", 0.0);
  if (!(std::abs(ior_offset) <= 0.05)) r.fail("ior_offset", "ior_offset must lie within [-0.05, 0.05]");
  const std::string glass = lens.optics.surfaces.at(0).medium_after.name;
  for (optics::SystemSurface& s : lens.optics.surfaces)
    if (s.medium_after.name == glass) s.medium_after.offset += ior_offset;
  r.finish();
  return lens;
}

LedProfile read_led_profile(core::ObjectReader& r, LedProfile p) {
  p.half_angle = r.number_or("emission_half_angle_deg", p.half_angle / kDeg) * kDeg;
  if (!(p.half_angle >= 1.0 * kDeg && p.half_angle <= 85.0 * kDeg))
    r.fail("emission_half_angle_deg", "emission_half_angle_deg (half intensity) must lie within [1, 85]");
  p.radiant_intensity_w_sr = 1e-3 * positive(r, "radiant_intensity_mw_sr", 1e3 * p.radiant_intensity_w_sr);
  p.radius = 0.5 * positive(r, "led_diameter_mm", 2.0 * p.radius);
  return p;
}

LedRing read_leds(const core::JsonDocument& doc, const std::string& pointer, const Lens& lens) {
  core::ObjectReader r(doc, pointer);
  LedRing ring;
  ring.count = r.integer_or("count", 25);
  if (ring.count < 1 || ring.count > 1000) r.fail("count", "count must lie within 1..1000");
  ring.radius = 0.5 * positive(r, "diameter_mm", 37.0);
  if (r.has("center_mm") == r.has("holder_z_mm"))
    r.fail(r.has("center_mm") ? "holder_z_mm" : "center_mm",
           "give either center_mm (fixed in the HMD frame) or holder_z_mm (on the lens holder), not both");
  if (r.has("center_mm")) {
    // Fixed in the headset, facing the eye: its local +z (emission axis) is the HMD's +z.
    ring.hmd_from_ring = Pose::Identity();
    ring.hmd_from_ring.translation() = read_vec3(r, "center_mm");
  } else {
    // On the holder, so it moves with the lens: centred on the lens axis at this lens-frame z, turned
    // by 180° about the lens's y so that it emits towards the eye (for an untilted lens the ring
    // frame is the HMD's, as with center_mm).
    const double z = r.number("holder_z_mm");
    ring.hmd_from_ring = lens.hmd_from_lens;
    ring.hmd_from_ring.translate(Vec3(0.0, 0.0, z));
    ring.hmd_from_ring.rotate(Eigen::AngleAxisd(std::numbers::pi, Vec3::UnitY()));
  }
  ring.first_led_angle = angle_deg(r, "first_led_angle_deg", 90.0, 360.0);
  ring.wavelength_nm = positive(r, "wavelength_nm", 830.0);
  ring.profile = read_led_profile(r, ring.profile);
  ring.on = r.boolean_or("on", true);
  r.finish();
  return ring;
}

LensHolder read_holder(const core::JsonDocument& doc, const std::string& pointer, const Lens& lens) {
  core::ObjectReader r(doc, pointer);
  LensHolder h;
  const double lens_radius = optics::aperture_outer_radius(lens.optics.surfaces.front().surface.aperture);
  h.inner_radius = lens_radius;
  h.inner_radius = 0.5 * positive(r, "inner_diameter_mm", 2.0 * h.inner_radius);
  h.outer_radius = 0.5 * positive(r, "outer_diameter_mm", 2.0 * h.outer_radius);
  h.eye_face_z = r.number_or("eye_face_mm", h.eye_face_z);
  h.display_face_z = r.number_or("display_face_mm", h.display_face_z);
  h.albedo = fraction(r, "albedo", h.albedo);
  h.ring_inner_radius = 0.5 * positive(r, "ring_inner_diameter_mm", 2.0 * h.ring_inner_radius);
  h.ring_outer_radius = 0.5 * positive(r, "ring_outer_diameter_mm", 2.0 * h.ring_outer_radius);
  h.ring_albedo = fraction(r, "ring_albedo", h.ring_albedo);
  if (h.inner_radius < lens_radius - 1e-9)
    r.fail("inner_diameter_mm", "the holder's inner diameter (" + core::format_number(2 * h.inner_radius) +
                                    " mm) is smaller than the lens (" + core::format_number(2 * lens_radius) +
                                    " mm)");
  if (!(h.inner_radius <= h.ring_inner_radius && h.ring_inner_radius < h.ring_outer_radius &&
        h.ring_outer_radius <= h.outer_radius))
    r.fail("ring_inner_diameter_mm",
           "need inner_diameter ≤ ring_inner_diameter < ring_outer_diameter ≤ outer_diameter");
  if (!(h.display_face_z > h.eye_face_z))
    r.fail("display_face_mm", "the display face must lie on the display side of the eye face");
  r.finish();
  return h;
}

OpticsDust read_dust(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  OpticsDust dust;
  dust.lens = fraction(r, "lens", 0.0);
  dust.hot_mirror = fraction(r, "hot_mirror", 0.0);
  dust.seed = read_seed(r);
  r.finish();
  return dust;
}

OpticsHaze read_haze(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  OpticsHaze haze;
  for (auto [key, value] : {std::pair{"lens", &haze.lens}, std::pair{"hot_mirror", &haze.hot_mirror}}) {
    *value = r.number_or(key, 0.0);
    if (!(*value >= 0.0 && *value <= 0.1))
      r.fail(key, std::string(key) + " must lie within [0, 0.1] (a TIS)");
  }
  haze.smears = fraction(r, "smears", 0.0);
  haze.seed = read_seed(r);
  r.finish();
  return haze;
}

RingLights read_ring_lights(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  RingLights lights;
  lights.on = r.boolean_or("on", false);
  const nlohmann::json& list = r.value("positions_mm");
  if (!list.is_array() || list.empty() || list.size() > 64)
    r.fail("positions_mm", "expected a list of 1 to 64 positions [[x, y, z], ...]");
  for (size_t i = 0; i < list.size(); ++i) {
    const nlohmann::json& p = list[i];
    if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() || !p[2].is_number())
      r.fail("positions_mm", "entry " + std::to_string(i) + " is not [x, y, z] in mm");
    lights.positions_in_hmd.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  }
  lights.aim_in_hmd = read_vec3(r, "aim_mm");
  for (const Vec3& p : lights.positions_in_hmd)
    if ((lights.aim_in_hmd - p).norm() < 1e-6) r.fail("aim_mm", "aim_mm coincides with an LED position");
  lights.profile = read_led_profile(r, lights.profile);
  r.finish();
  return lights;
}

Display read_display(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  Display d;
  d.hmd_from_display = Pose::Identity();
  d.hmd_from_display.translation() = read_vec3(r, "center_mm");
  const std::vector<double> size = r.numbers("size_mm");
  if (size.size() != 2 || !(size[0] > 0.0) || !(size[1] > 0.0))
    r.fail("size_mm", "expected [width, height] in mm, both > 0");
  d.width = size[0];
  d.height = size[1];
  const std::array<int, 2> res = read_resolution(r);
  d.width_px = res[0];
  d.height_px = res[1];
  d.albedo = fraction(r, "albedo", d.albedo);
  d.on = r.boolean_or("on", false);
  d.pattern = r.string_or("pattern", "white");
  if (d.pattern != "white" && d.pattern != "checkerboard")
    r.fail("pattern", "pattern must be \"white\" or \"checkerboard\"");
  if (r.has("checker_squares")) {
    const std::vector<double> sq = r.numbers("checker_squares");
    if (sq.size() != 2 || sq[0] < 1 || sq[1] < 1 || sq[0] > 1000 || sq[1] > 1000 ||
        sq[0] != std::floor(sq[0]) || sq[1] != std::floor(sq[1]))
      r.fail("checker_squares", "expected [columns, rows], whole numbers from 1 to 1000");
    d.checker_columns = static_cast<int>(sq[0]);
    d.checker_rows = static_cast<int>(sq[1]);
  }
  d.radiance_w_m2_sr = r.number_or("radiance_w_m2_sr", d.radiance_w_m2_sr);
  if (!(d.radiance_w_m2_sr >= 0.0)) r.fail("radiance_w_m2_sr", "radiance_w_m2_sr must be ≥ 0");
  r.finish();
  return d;
}

Sensor read_sensor(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  Sensor s;
  s.pixel_pitch_um = positive(r, "pixel_pitch_um", s.pixel_pitch_um);
  s.f_number = positive(r, "f_number", s.f_number);
  s.exposure_ms = positive(r, "exposure_ms", s.exposure_ms);
  s.quantum_efficiency = fraction(r, "quantum_efficiency", s.quantum_efficiency);
  s.full_well_e = positive(r, "full_well_e", s.full_well_e);
  s.read_noise_e = r.number_or("read_noise_e", s.read_noise_e);
  if (!(s.read_noise_e >= 0.0)) r.fail("read_noise_e", "read_noise_e must be ≥ 0");
  s.gain = positive(r, "gain", s.gain);
  s.bits = r.integer_or("bits", s.bits);
  if (s.bits != 8 && s.bits != 10 && s.bits != 12 && s.bits != 16)
    r.fail("bits", "bits must be 8, 10, 12 or 16");
  s.shot_noise = r.boolean_or("shot_noise", s.shot_noise);
  s.vignetting = r.boolean_or("vignetting", s.vignetting);
  s.focus_distance_mm = r.number_or("focus_distance_mm", 0.0);
  if (!(s.focus_distance_mm >= 0.0))
    r.fail("focus_distance_mm", "focus_distance_mm must be ≥ 0 (0: pinhole)");
  r.finish();
  return s;
}

HotMirror read_mirror(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  HotMirror m;
  const Vec3 center = read_vec3(r, "center_mm");
  // Tilted about the vertical axis; its coated face (local +z) faces the eye side and the camera.
  const double tilt = angle_deg(r, "tilt_deg", 19.5, 60.0);
  m.hmd_from_mirror = optics::pose_from_yaw_pitch_roll(center, tilt, 0.0, 0.0);
  m.width = positive(r, "width_mm", 80.0);
  m.height = positive(r, "height_mm", 80.0);
  m.thickness = positive(r, "thickness_mm", 2.0);
  m.present = r.boolean_or("present", true);
  m.glass = *optics::find_material("bk7");
  if (r.has("glass")) {
    r.value("glass");
    m.glass = read_medium(doc, r.child("glass"));
  }
  if (r.has("coating")) {
    r.value("coating");
    core::ObjectReader c(doc, r.child("coating"));
    m.coating.edge_nm = c.number_or("edge_nm", m.coating.edge_nm);
    m.coating.edge_width_nm = c.number_or("edge_width_nm", m.coating.edge_width_nm);
    m.coating.effective_index = c.number_or("effective_index", m.coating.effective_index);
    m.coating.max_reflectance = c.number_or("max_reflectance", m.coating.max_reflectance);
    m.coating.max_transmittance = c.number_or("max_transmittance", m.coating.max_transmittance);
    if (const std::string_view problem = m.coating.validate(); !problem.empty())
      c.fail("", std::string(problem));
    c.finish();
  }
  r.finish();
  return m;
}

EyeCamera read_camera(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  EyeCamera cam;
  const std::array<int, 2> res = read_resolution(r);
  // An eye camera renders at most what hmdsim reads back: a render holds about 35 bytes a pixel
  // (radiance, mask, sensor signal, encoded outputs; 552 MiB at the bound), under 1 GiB.
  if (static_cast<long>(res[0]) * res[1] > core::kMaxImagePixels)
    r.fail("resolution_px", std::to_string(res[0]) + " x " + std::to_string(res[1]) +
                                " px is over the " + std::to_string(core::kMaxImagePixels >> 20) +
                                " Mi px (4096 x 4096) an eye camera may have");
  // Either a diagonal field of view (square pixels, centred principal point) or explicit intrinsics.
  if (r.has("intrinsics") == r.has("diagonal_fov_deg"))
    r.fail("diagonal_fov_deg", "give exactly one of diagonal_fov_deg and intrinsics {fx, fy, cx, cy}");
  if (r.has("intrinsics")) {
    r.value("intrinsics");
    core::ObjectReader k(doc, r.child("intrinsics"));
    cam.intrinsics.width = res[0];
    cam.intrinsics.height = res[1];
    cam.intrinsics.fx = k.number("fx");
    cam.intrinsics.fy = k.number("fy");
    cam.intrinsics.cx = k.number("cx");
    cam.intrinsics.cy = k.number("cy");
    k.finish();
  } else {
    const double fov = r.number("diagonal_fov_deg");
    if (!(fov > 0.0 && fov < 170.0)) r.fail("diagonal_fov_deg", "diagonal_fov_deg must lie within (0, 170)");
    cam.intrinsics = optics::Camera::from_diagonal_fov(res[0], res[1], fov * kDeg);
  }
  if (r.has("distortion")) {
    r.value("distortion");
    core::ObjectReader d(doc, r.child("distortion"));
    optics::Distortion& k = cam.intrinsics.distortion;
    k.k1 = d.number_or("k1", 0.0);
    k.k2 = d.number_or("k2", 0.0);
    k.k3 = d.number_or("k3", 0.0);
    k.p1 = d.number_or("p1", 0.0);
    k.p2 = d.number_or("p2", 0.0);
    d.finish();
  }
  const Vec3 position = read_vec3(r, "position_mm");
  const Vec3 target = read_vec3(r, "look_at_mm");
  const Vec3 up = r.has("up") ? read_vec3(r, "up") : Vec3::UnitY();
  const Vec3 view = target - position;
  if (view.norm() < 1e-6) r.fail("look_at_mm", "look_at_mm must differ from position_mm");
  if (!(up.norm() > 0.0) || view.normalized().cross(up.normalized()).norm() < 1e-6)
    r.fail("up", "up must be non-zero and not parallel to the viewing direction");
  cam.hmd_from_camera = look_at(position, target, up);
  if (r.has("sensor")) {
    r.value("sensor");
    cam.sensor = read_sensor(doc, r.child("sensor"));
  }
  if (const std::string problem = cam.intrinsics.validate(); !problem.empty()) r.fail("", problem);
  r.finish();
  return cam;
}

/// Rejects impossible layouts: the eye must sit behind the lens (towards +z) and in front of the LEDs'
/// plane, camera and eye on the hot mirror's coated side, and the mirror must reflect the LEDs' light.
void check_layout(const core::JsonDocument& doc, const Scene& s) {
  const Vec3 apex = s.eye.hmd_from_eye() * s.eye.eye_from_system() * Vec3::Zero();
  const Vec3 lens_vertex = s.lens.hmd_from_lens.translation();
  if (apex.z() < lens_vertex.z() + 1.0)
    doc.fail("/eye/center_mm", "the corneal apex (z = " + core::format_number(apex.z()) +
                                   " mm) must lie at least 1 mm behind the lens's eye-side vertex (z = " +
                                   core::format_number(lens_vertex.z()) + " mm)");
  if (s.leds.hmd_from_ring.translation().z() >= apex.z())
    doc.fail("/headset/led_ring/center_mm",
             "the LED ring must lie in front of the eye (z below the corneal apex's " +
                 core::format_number(apex.z()) + " mm)");
  if (s.eye.spectacles) {
    // The spectacle lens and its frame must stay on the eye's side of the headset lens.
    const SpectacleLens lens =
        design_spectacle_lens(*s.eye.spectacles, s.eye.center_in_hmd, s.eye.apex_distance, s.wavelength_nm);
    const double r = 0.5 * s.eye.spectacles->diameter_mm, outer = r + s.eye.spectacles->frame_width_mm;
    double nearest = (lens.hmd_from_front * Vec3::Zero()).z();
    for (int k = 0; k < 32; ++k) {
      const double phi = 2.0 * std::numbers::pi * k / 32;
      for (const double radius : {r, outer})
        nearest = std::min(
            nearest,
            (lens.hmd_from_back * Vec3(radius * std::cos(phi), radius * std::sin(phi), lens.rim_z_max)).z());
    }
    if (nearest < lens_vertex.z() + 1.0)
      doc.fail("/eye/spectacles/vertex_distance_mm",
               "the spectacles reach z = " + core::format_number(nearest) +
                   " mm, within 1 mm of the headset lens's eye-side vertex (z = " +
                   core::format_number(lens_vertex.z()) +
                   " mm): move the eye back (eye.center_mm) or the spectacles closer to it");
  }
  if (!s.mirror.present) return;
  const Vec3 n = s.mirror.hmd_from_mirror.linear().col(2), m = s.mirror.hmd_from_mirror.translation();
  if ((s.camera.hmd_from_camera.translation() - m).dot(n) <= 0.0)
    doc.fail("/headset/camera/position_mm",
             "the camera must be on the hot mirror's coated side (towards the eye)");
  if ((apex - m).dot(n) <= 0.0) doc.fail("/eye/center_mm", "the eye must be on the hot mirror's coated side");
  const double incidence = std::acos(std::abs(n.z()));
  const double led = s.leds.wavelength_nm;
  if (s.mirror.coating.reflectance(led, incidence) < 0.5)
    doc.fail("/headset/led_ring/wavelength_nm",
             "the hot mirror reflects only " + core::format_number(s.mirror.coating.reflectance(led, incidence)) +
                 " at " + core::format_number(led) + " nm and " +
                 core::format_number(incidence * 180.0 / std::numbers::pi) +
                 " deg: the eye camera would not see the eye");
}

/// `meshes`: glTF files placed by position, yaw/pitch/roll (R = Ry·Rx·Rz) and scale.
std::vector<ExtraMesh> read_meshes(const core::JsonDocument& doc, core::ObjectReader& parent) {
  std::vector<ExtraMesh> out;
  const nlohmann::json& list = parent.value("meshes");
  if (!list.is_array()) parent.fail("meshes", "expected a list of mesh objects");
  for (size_t i = 0; i < list.size(); ++i) {
    core::ObjectReader r(doc, parent.child("meshes") + "/" + std::to_string(i));
    const std::string file = relative_file(doc, r, "file", "glTF file");
    const Vec3 position = r.has("position_mm") ? read_vec3(r, "position_mm") : Vec3::Zero();
    const double yaw = angle_deg(r, "yaw_deg", 0.0, 360.0), pitch = angle_deg(r, "pitch_deg", 0.0, 360.0),
                 roll = angle_deg(r, "roll_deg", 0.0, 360.0);
    const double scale = positive(r, "scale", 1.0);
    const std::string mask = r.string_or("class", "background");
    static const char* const kClasses[] = {"background", "skin", "lens_holder", "reflective_ring"};
    if (std::find(std::begin(kClasses), std::end(kClasses), mask) == std::end(kClasses))
      r.fail("class", "class must be background, skin, lens_holder or reflective_ring");
    const bool has_albedo = r.has("albedo");
    const double albedo = fraction(r, "albedo", 0.5);
    r.finish();
    const Pose hmd_from_mesh = optics::pose_from_yaw_pitch_roll(position, yaw, pitch, roll);
    for (TriangleMesh& m : load_gltf(file)) {
      for (Vec3& v : m.positions) v = hmd_from_mesh * (scale * v);
      if (has_albedo) m.albedo = albedo;
      out.push_back(ExtraMesh{file, std::move(m), mask});
    }
  }
  return out;
}

}  // namespace

void set_gaze(Scene& scene, double yaw, double pitch) {
  Eye& eye = scene.eye;
  eye.yaw = yaw;
  eye.pitch = pitch;
  if (eye.eyelids_file.empty()) return;
  std::vector<TriangleMesh> lids = blended_eyelids(eye);
  for (size_t m = 0; m < lids.size() && m < eye.eyelids.size(); ++m) lids[m].albedo = eye.eyelids[m].albedo;
  eye.eyelids = std::move(lids);
}

Scene load_scene_file(const std::string& path, const std::vector<std::string>& overrides) {
  core::JsonDocument doc = core::JsonDocument::from_file(path);
  for (const std::string& o : overrides) {
    const std::string origin = "--set " + o;
    const auto eq = o.find('=');
    if (eq == std::string::npos || eq == 0) throw InputError(origin + ": expected key.path=value");
    std::string pointer;
    const std::string key_path = o.substr(0, eq);
    for (size_t at = 0; at <= key_path.size();) {
      const size_t dot = std::min(key_path.find('.', at), key_path.size());
      if (dot == at) throw InputError(origin + ": empty key in " + core::quoted(key_path));
      pointer += "/" + core::escape_pointer_token(key_path.substr(at, dot - at));
      at = dot + 1;
    }
    const std::string text = o.substr(eq + 1);
    nlohmann::json value = nlohmann::json::parse(text, nullptr, false);
    if (value.is_discarded()) {
      char* end = nullptr;
      const double number = std::strtod(text.c_str(), &end);
      if (!text.empty() && *end == '\0' && std::isinf(number) && text.find_first_of("iInN") == std::string::npos)
        throw InputError(origin + ": " + pointer + ": number " + text + " is out of range (too large for a double)");
      value = text;  // a bare word: a string
    }
    doc.apply_override(pointer, value, origin);
  }
  core::ObjectReader r(doc, "");
  const std::string format = r.string("format");
  if (format != kSceneFormat)
    r.fail("format", "unsupported format " + core::quoted(format) + " (this build reads " +
                         core::quoted(kSceneFormat) + ")");
  Scene scene;
  scene.file = path;
  scene.name = r.string("name");
  r.string_or("description", "");
  r.value("eye");
  scene.eye = read_eye(doc, r.child("eye"));
  r.value("headset");
  core::ObjectReader h(doc, r.child("headset"));
  h.value("lens");
  scene.lens = read_lens(doc, h.child("lens"));
  h.value("led_ring");
  scene.leds = read_leds(doc, h.child("led_ring"), scene.lens);
  h.value("hot_mirror");
  scene.mirror = read_mirror(doc, h.child("hot_mirror"));
  h.value("camera");
  scene.camera = read_camera(doc, h.child("camera"));
  scene.holder.inner_radius =
      optics::aperture_outer_radius(scene.lens.optics.surfaces.front().surface.aperture);
  if (h.has("lens_holder")) {
    h.value("lens_holder");
    scene.holder = read_holder(doc, h.child("lens_holder"), scene.lens);
  }
  if (h.has("ring_lights")) {
    h.value("ring_lights");
    scene.ring_lights = read_ring_lights(doc, h.child("ring_lights"));
  }
  if (h.has("display")) {
    h.value("display");
    scene.display = read_display(doc, h.child("display"));
  }
  if (h.has("dust")) {
    h.value("dust");
    scene.dust = read_dust(doc, h.child("dust"));
  }
  if (h.has("haze")) {
    h.value("haze");
    scene.haze = read_haze(doc, h.child("haze"));
  }
  h.finish();
  if (r.has("meshes")) scene.meshes = read_meshes(doc, r);
  // The rendering wavelength: the LED ring's unless the scene names one (a visible capture of the
  // display, say).
  scene.wavelength_nm = scene.leds.wavelength_nm;
  const std::string wavelength_field =
      r.has("wavelength_nm") ? "/wavelength_nm" : h.child("led_ring") + "/wavelength_nm";
  if (r.has("wavelength_nm")) scene.wavelength_nm = positive(r, "wavelength_nm", scene.wavelength_nm);
  check_layout(doc, scene);
  for (const optics::System* s : {&scene.eye.optics, &scene.lens.optics})
    if (const std::string problem = wavelength_problem(*s, scene.wavelength_nm); !problem.empty())
      doc.fail(wavelength_field, problem);
  if (!scene.mirror.glass.valid_at(scene.wavelength_nm))
    doc.fail(wavelength_field, "the hot mirror's glass " + core::quoted(scene.mirror.glass.name) +
                                   " has no data at " + core::format_number(scene.wavelength_nm) + " nm");
  r.finish();
  return scene;
}

namespace {

/// `path` (relative to `from_dir`, or absolute) as a path relative to `to_dir`.
std::string rebased(const std::string& path, const fs::path& from_dir, const fs::path& to_dir) {
  const fs::path absolute = fs::absolute(from_dir / path).lexically_normal();
  return fs::relative(absolute, fs::absolute(to_dir)).generic_string();
}

}  // namespace

void write_scene_file(nlohmann::json s, const std::string& source, const std::string& output) {
  const fs::path from = fs::path(source).parent_path(), to = fs::path(output).parent_path();
  const auto rebase = [&](nlohmann::json& name) {
    if (name.is_string()) name = rebased(name.get<std::string>(), from, to);
  };
  if (s.contains("eye"))
    for (const char* key : {"system", "eyelids"})
      if (s["eye"].contains(key)) rebase(s["eye"][key]);
  if (s.contains("headset") && s["headset"].contains("lens") && s["headset"]["lens"].contains("system"))
    rebase(s["headset"]["lens"]["system"]);
  if (s.contains("meshes"))
    for (nlohmann::json& m : s["meshes"])
      if (m.contains("file")) rebase(m["file"]);
  const std::string text = s.dump(2) + "\n";
  // Validate before writing: a temporary beside the output, loaded as a scene, then renamed by the
  // atomic writer (the check's file is removed either way).
  const std::string check = output + ".check.json";
  core::write_file_atomically(check, text);
  try {
    load_scene_file(check);
  } catch (...) {
    fs::remove(check);
    throw;
  }
  fs::remove(check);
  core::write_file_atomically(output, text);
}

}  // namespace hmd::sim
