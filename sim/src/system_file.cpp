#include "hmd/sim/system_file.hpp"

#include <cmath>
#include <map>
#include <sstream>

namespace hmd::sim {
namespace {

using optics::Medium;
using optics::Surface;

std::string catalogue_names() {
  std::string out;
  for (const Medium& m : optics::material_catalogue()) out += (out.empty() ? "" : ", ") + m.name;
  return out;
}

Medium read_inline_medium(const core::JsonDocument& doc, const std::string& pointer, const std::string& name) {
  core::ObjectReader r(doc, pointer);
  const std::string model = r.string("model");
  Medium m;
  m.name = name;
  double default_min = 400.0, default_max = 1000.0;
  if (model == "constant") {
    m.dispersion = optics::ConstantIndex{r.number("n")};
  } else if (model == "cauchy") {
    m.dispersion = optics::Cauchy{r.number("A"), r.number_or("B_um2", 0.0), r.number_or("C_um4", 0.0)};
  } else if (model == "sellmeier") {
    m.dispersion = optics::Sellmeier{r.numbers("B"), r.numbers("C_um2")};
  } else if (model == "navarro") {
    const std::vector<double> n = r.numbers("n_365_486_656_1014nm");
    if (n.size() != 4) r.fail("n_365_486_656_1014nm", "expected 4 indices (at 365, 486.1, 656.3, 1014 nm)");
    m.dispersion = optics::NavarroDispersion{{n[0], n[1], n[2], n[3]}};
    default_min = 365.0;
    default_max = 1014.0;
  } else if (model == "table") {
    optics::TabulatedIndex t{r.numbers("wavelength_nm"), r.numbers("n")};
    if (!t.wavelength_nm.empty()) {
      default_min = t.wavelength_nm.front();
      default_max = t.wavelength_nm.back();
    }
    m.dispersion = std::move(t);
  } else {
    r.fail("model", "unknown medium model " + core::quoted(model) +
                        " (expected constant, cauchy, sellmeier, navarro, table)");
  }
  if (const std::string problem = optics::check_dispersion(m.dispersion); !problem.empty())
    r.fail("", problem);
  m.min_wavelength_nm = r.number_or("min_wavelength_nm", default_min);
  m.max_wavelength_nm = r.number_or("max_wavelength_nm", default_max);
  if (!(m.min_wavelength_nm > 0.0 && m.min_wavelength_nm < m.max_wavelength_nm))
    r.fail("max_wavelength_nm", "the validity range needs 0 < min_wavelength_nm < max_wavelength_nm");
  r.finish();
  // A model can still give n < 1 or NaN inside its range (a Sellmeier pole): sample the range.
  for (int i = 0; i <= 100; ++i) {
    const double nm = m.min_wavelength_nm + (m.max_wavelength_nm - m.min_wavelength_nm) * i / 100.0;
    const double n = m.index(nm);
    if (!(n >= 1.0))
      doc.fail(pointer, "refractive index " + core::format_number(n) + " at " + core::format_number(nm) +
                            " nm is below 1 or undefined");
  }
  return m;
}

/// A medium reference inside a system: a custom name from "media", a catalogue name, or inline.
Medium resolve_medium(const core::JsonDocument& doc, const std::string& pointer,
                      const std::map<std::string, Medium>& custom) {
  const nlohmann::json& v = doc.root().at(nlohmann::json::json_pointer(pointer));
  if (v.is_string()) {
    const std::string name = v.get<std::string>();
    if (const auto it = custom.find(name); it != custom.end()) return it->second;
  }
  return read_medium(doc, pointer);
}

double read_radius(core::ObjectReader& r) {
  const double radius = r.number("radius_mm");
  if (radius == 0.0)
    r.fail("radius_mm", "radius_mm must be non-zero (use \"type\": \"plane\" for a flat surface)");
  if (std::abs(radius) < 1e-3) r.fail("radius_mm", "|radius_mm| must be at least 0.001 mm");
  return radius;
}

optics::Shape read_shape(core::ObjectReader& r, const std::string& type) {
  if (type == "plane") return optics::Plane{};
  if (type == "sphere") return optics::Sphere{1.0 / read_radius(r)};
  if (type == "conic") {
    const double c = 1.0 / read_radius(r);
    return optics::Conic{c, r.number("conic")};
  }
  if (type == "even_asphere") {
    optics::EvenAsphere a;
    a.curvature = 1.0 / read_radius(r);
    a.conic = r.number_or("conic", 0.0);
    if (r.has("coefficients")) {
      r.value("coefficients");
      core::ObjectReader c(r.doc(), r.child("coefficients"));
      for (const std::string& key : c.keys()) {
        int power = 0;
        if (key.size() >= 2 && key[0] == 'A') power = std::atoi(key.c_str() + 1);
        if (power < optics::EvenAsphere::kFirstPower || power > optics::EvenAsphere::kLastPower ||
            power % 2 || key != "A" + std::to_string(power))
          c.fail(key, "unknown coefficient " + core::quoted(key) + " (expected A4, A6, ..., A16)");
        a.coefficients[(power - optics::EvenAsphere::kFirstPower) / 2] = c.number(key);
      }
    }
    return a;
  }
  r.fail("type", "unknown surface type " + core::quoted(type) + " (expected plane, sphere, conic, even_asphere)");
}

optics::Aperture read_aperture(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  const std::string type = r.string("type");
  optics::Aperture aperture;
  auto positive = [&](const std::string& key) {
    const double x = r.number(key);
    if (!(x > 0.0)) r.fail(key, key + " must be > 0");
    return x;
  };
  if (type == "circular") {
    aperture = optics::CircularAperture{positive("radius_mm")};
  } else if (type == "annular") {
    const double inner = r.number("inner_radius_mm");
    const double outer = positive("outer_radius_mm");
    if (!(inner >= 0.0 && inner < outer))
      r.fail("inner_radius_mm", "inner_radius_mm must satisfy 0 <= inner < outer_radius_mm");
    aperture = optics::AnnularAperture{inner, outer};
  } else if (type == "rectangular") {
    aperture = optics::RectangularAperture{0.5 * positive("width_mm"), 0.5 * positive("height_mm")};
  } else {
    r.fail("type", "unknown aperture type " + core::quoted(type) + " (expected circular, annular, rectangular)");
  }
  r.finish();
  return aperture;
}

/// Rejects consecutive surfaces that cross inside their common aperture (negative edge thickness).
void check_no_crossing(const core::JsonDocument& doc, const std::string& surfaces_pointer,
                       const optics::System& s) {
  for (size_t i = 0; i + 1 < s.surfaces.size(); ++i) {
    const double r_max = std::min(optics::aperture_outer_radius(s.surfaces[i].surface.aperture),
                                  optics::aperture_outer_radius(s.surfaces[i + 1].surface.aperture));
    if (!std::isfinite(r_max)) continue;
    for (int k = 1; k <= 64; ++k) {
      const double r = r_max * k / 64.0;
      const double gap = s.surfaces[i].thickness + optics::sag(s.surfaces[i + 1].surface.shape, r * r) -
                         optics::sag(s.surfaces[i].surface.shape, r * r);
      if (gap < -1e-9)
        doc.fail(surfaces_pointer + "/" + std::to_string(i) + "/thickness_mm",
                 "surfaces " + std::to_string(i) + " and " + std::to_string(i + 1) + " cross: the gap is " +
                     core::format_number(gap) + " mm at r = " + core::format_number(r) +
                     " mm (increase thickness_mm or reduce the apertures)");
    }
  }
}

}  // namespace

Medium read_medium(const core::JsonDocument& doc, const std::string& pointer) {
  const nlohmann::json& v = doc.root().at(nlohmann::json::json_pointer(pointer));
  if (v.is_string()) {
    const std::string name = v.get<std::string>();
    if (const Medium* m = optics::find_material(name)) return *m;
    doc.fail(pointer, "unknown medium " + core::quoted(name) + " (catalogue: " + catalogue_names() + ")");
  }
  if (!v.is_object())
    doc.fail(pointer, "expected a medium name or a medium object, found " + core::describe_type(v));
  return read_inline_medium(doc, pointer, "inline");
}

optics::System read_system(const core::JsonDocument& doc, const std::string& pointer) {
  core::ObjectReader r(doc, pointer);
  const std::string format = r.string("format");
  if (format != kSystemFormat)
    r.fail("format",
           "unsupported format " + core::quoted(format) + " (this build reads " + core::quoted(kSystemFormat) + ")");
  optics::System system;
  system.name = r.string("name");
  r.string_or("description", "");
  r.string_or("source", "");
  system.design_wavelength_nm = r.number("design_wavelength_nm");
  if (!(system.design_wavelength_nm > 0.0))
    r.fail("design_wavelength_nm", "design_wavelength_nm must be > 0");

  std::map<std::string, Medium> custom;
  if (r.has("media")) {
    r.value("media");
    core::ObjectReader media(doc, r.child("media"));
    for (const std::string& name : media.keys()) {
      media.value(name);
      if (optics::find_material(name))
        media.fail(name, "medium " + core::quoted(name) + " shadows a catalogue medium");
      if (!doc.root().at(nlohmann::json::json_pointer(media.child(name))).is_object())
        media.fail(name, "expected a medium object");
      custom.emplace(name, read_inline_medium(doc, media.child(name), name));
    }
  }
  system.object_medium = *optics::find_material("air");
  if (r.has("object_medium")) {
    r.value("object_medium");
    system.object_medium = resolve_medium(doc, r.child("object_medium"), custom);
  }

  const nlohmann::json& surfaces = r.value("surfaces");
  if (!surfaces.is_array() || surfaces.empty())
    r.fail("surfaces", "expected a non-empty array of surfaces, found " + core::describe_type(surfaces));
  for (size_t i = 0; i < surfaces.size(); ++i) {
    const std::string at = r.child("surfaces") + "/" + std::to_string(i);
    core::ObjectReader s(doc, at);
    optics::SystemSurface surface;
    surface.name = s.string_or("name", "surface " + std::to_string(i));
    surface.surface.shape = read_shape(s, s.string("type"));
    if (s.has("aperture")) {
      s.value("aperture");
      surface.surface.aperture = read_aperture(doc, s.child("aperture"));
    }
    const double domain = optics::sag_domain_radius(surface.surface.shape);
    const double extent = optics::aperture_outer_radius(surface.surface.aperture);
    const bool unbounded = std::holds_alternative<optics::Unbounded>(surface.surface.aperture);
    if (unbounded && std::holds_alternative<optics::EvenAsphere>(surface.surface.shape))
      s.fail("",
             "an even asphere needs an \"aperture\": its polynomial is defined over the clear aperture only");
    if (!unbounded && extent > domain) {
      const bool sphere = std::holds_alternative<optics::Sphere>(surface.surface.shape);
      s.fail("aperture", "the aperture reaches r = " + core::format_number(extent) + " mm, beyond the " +
                             (sphere ? "sphere's radius " : "conic's sag domain r < ") +
                             core::format_number(domain) + " mm");
    }
    const bool last = i + 1 == surfaces.size();
    surface.thickness = last ? s.number_or("thickness_mm", 0.0) : s.number("thickness_mm");
    if (surface.thickness < 0.0)
      s.fail("thickness_mm", "thickness_mm must be >= 0 (sequential system files have no mirrors)");
    s.value("medium");
    surface.medium_after = resolve_medium(doc, s.child("medium"), custom);
    surface.is_stop = s.boolean_or("stop", false);
    if (surface.is_stop) {
      if (system.stop_index() >= 0) s.fail("stop", "only one surface may be the aperture stop");
      if (!std::holds_alternative<optics::CircularAperture>(surface.surface.aperture))
        s.fail("stop", "the aperture stop needs a circular aperture (its radius is the stop radius)");
    }
    s.finish();
    system.surfaces.push_back(std::move(surface));
  }
  r.finish();
  check_no_crossing(doc, r.child("surfaces"), system);
  if (const std::string problem = wavelength_problem(system, system.design_wavelength_nm); !problem.empty())
    r.fail("design_wavelength_nm", problem);
  return system;
}

optics::System load_system_file(const std::string& path) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  return read_system(doc, "");
}

std::string wavelength_problem(const optics::System& system, double wavelength_nm) {
  if (!std::isfinite(wavelength_nm) || wavelength_nm <= 0.0)
    return "wavelength must be a positive number of nm";
  const Medium* bad = system.medium_invalid_at(wavelength_nm);
  if (!bad) return {};
  return core::format_number(wavelength_nm) + " nm is outside medium " + core::quoted(bad->name) + "'s data range " +
         core::format_number(bad->min_wavelength_nm) + "-" + core::format_number(bad->max_wavelength_nm) + " nm";
}

}  // namespace hmd::sim
