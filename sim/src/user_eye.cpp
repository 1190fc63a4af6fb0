#include "hmd/sim/user_eye.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <variant>

#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/random.hpp"

namespace hmd::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

}  // namespace

UserEye user_of(const Eye& eye) {
  const optics::Shape& s = eye.optics.surfaces.at(0).surface.shape;
  UserEye u;
  u.side = eye.side;
  u.kappa_horizontal_deg = eye.kappa_horizontal / kDeg;
  u.kappa_vertical_deg = eye.kappa_vertical / kDeg;
  u.cornea_radius_mm = 1.0 / optics::vertex_curvature(s);
  u.cornea_conic = std::holds_alternative<optics::Conic>(s)        ? std::get<optics::Conic>(s).conic
                   : std::holds_alternative<optics::EvenAsphere>(s) ? std::get<optics::EvenAsphere>(s).conic
                                                                    : 0.0;
  u.apex_distance_mm = eye.apex_distance;
  u.eye_center_in_hmd = eye.center_in_hmd;
  return u;
}

UserEye draw_user(const Eye& eye, std::uint64_t seed, const UserPopulation& p) {
  core::Rng rng(seed, 0x75736572u);  // "user"
  const auto draw = [&](double mean, double sd) { return mean + sd * std::clamp(rng.normal(), -3.0, 3.0); };
  UserEye u = user_of(eye);
  u.kappa_horizontal_deg = draw(p.kappa_horizontal_deg, p.kappa_horizontal_sd);
  u.kappa_vertical_deg = draw(p.kappa_vertical_deg, p.kappa_vertical_sd);
  u.cornea_radius_mm = draw(p.cornea_radius_mm, p.cornea_radius_sd);
  u.apex_distance_mm = eye.apex_distance + draw(p.eyeball_radius_mm, p.eyeball_radius_sd) - eye.eyeball_radius;
  return u;
}

Scene with_user(const Scene& scene, const UserEye& user) {
  if (user.side != scene.eye.side)
    throw InputError("the user file is for the " + user.side + " eye, the headset models the " + scene.eye.side);
  Scene s = scene;
  Eye& eye = s.eye;
  eye.kappa_horizontal = user.kappa_horizontal_deg * kDeg;
  eye.kappa_vertical = user.kappa_vertical_deg * kDeg;
  // A conic, as a scene's cornea_anterior_radius_mm and cornea_conic make it.
  eye.optics.surfaces.at(0).surface.shape = optics::Conic{1.0 / user.cornea_radius_mm, user.cornea_conic};
  eye.eyeball_radius += user.apex_distance_mm - eye.apex_distance;
  eye.apex_distance = user.apex_distance_mm;
  eye.center_in_hmd = user.eye_center_in_hmd;
  if (!eye.sclera_junction_radius())
    throw InputError("the user's anterior cornea (radius " + core::format_number(user.cornea_radius_mm) +
                     " mm, conic " + core::format_number(user.cornea_conic) + ") does not meet the eyeball sphere");
  return s;
}

Scene with_user_file(const Scene& scene, const std::string& path) {
  const UserEye user = read_user_file(path);
  try {
    return with_user(scene, user);
  } catch (const InputError& e) {
    throw InputError(path + ": " + e.what());
  }
}

std::string user_range_problem(const UserEye& u) {
  struct Range {
    const char* key;
    double value, lo, hi;
  };
  for (const Range& r : {Range{"kappa_horizontal_deg", u.kappa_horizontal_deg, -15.0, 15.0},
                         Range{"kappa_vertical_deg", u.kappa_vertical_deg, -15.0, 15.0},
                         Range{"cornea_anterior_radius_mm", u.cornea_radius_mm, 6.5, 9.5},
                         Range{"cornea_conic", u.cornea_conic, -1.0, 0.3},
                         Range{"apex_distance_mm", u.apex_distance_mm, 10.0, 17.0}})
    if (!(r.value >= r.lo && r.value <= r.hi))
      return std::string(r.key) + " must lie within [" + core::format_number(r.lo) + ", " + core::format_number(r.hi) +
             "] (a human eye), got " + core::format_number(r.value);
  return {};
}

nlohmann::json user_json(const UserEye& u) {
  const auto vec = [](const Vec3& v) { return nlohmann::json{v.x(), v.y(), v.z()}; };
  return {{"format", kUserFormat},
          {"side", u.side},
          {"kappa_horizontal_deg", u.kappa_horizontal_deg},
          {"kappa_vertical_deg", u.kappa_vertical_deg},
          {"cornea_anterior_radius_mm", u.cornea_radius_mm},
          {"cornea_conic", u.cornea_conic},
          {"apex_distance_mm", u.apex_distance_mm},
          {"eye_center_mm", vec(u.eye_center_in_hmd)},
          {"sigma",
           {{"kappa_horizontal_deg", u.sigma.kappa_horizontal_deg},
            {"kappa_vertical_deg", u.sigma.kappa_vertical_deg},
            {"cornea_anterior_radius_mm", u.sigma.cornea_radius_mm},
            {"cornea_conic", u.sigma.cornea_conic},
            {"apex_distance_mm", u.sigma.apex_distance_mm},
            {"eye_center_mm", vec(u.sigma.eye_center_mm)}}}};
}

UserEye read_user_file(const std::string& path) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  core::ObjectReader r(doc, "");
  if (r.string("format") != kUserFormat) r.fail("format", std::string("expected \"") + kUserFormat + "\"");
  UserEye u;
  u.side = r.string("side");
  if (u.side != "right" && u.side != "left") r.fail("side", "side must be \"left\" or \"right\"");
  u.kappa_horizontal_deg = r.number("kappa_horizontal_deg");
  u.kappa_vertical_deg = r.number("kappa_vertical_deg");
  u.cornea_radius_mm = r.number("cornea_anterior_radius_mm");
  u.cornea_conic = r.number("cornea_conic");
  u.apex_distance_mm = r.number("apex_distance_mm");
  if (const std::string why = user_range_problem(u); !why.empty()) r.fail(why.substr(0, why.find(' ')), why);
  const std::vector<double> c = r.numbers("eye_center_mm");
  if (c.size() != 3) r.fail("eye_center_mm", "expected 3 numbers (mm, HMD frame)");
  u.eye_center_in_hmd = Vec3(c[0], c[1], c[2]);
  if (r.has("sigma")) {
    core::ObjectReader s(doc, r.child("sigma"));
    const auto sigma = [&](const char* key) {
      const double v = s.number_or(key, 0.0);
      if (!(v >= 0.0)) s.fail(key, "a 1σ must be ≥ 0");
      return v;
    };
    u.sigma.kappa_horizontal_deg = sigma("kappa_horizontal_deg");
    u.sigma.kappa_vertical_deg = sigma("kappa_vertical_deg");
    u.sigma.cornea_radius_mm = sigma("cornea_anterior_radius_mm");
    u.sigma.cornea_conic = sigma("cornea_conic");
    u.sigma.apex_distance_mm = sigma("apex_distance_mm");
    if (s.has("eye_center_mm")) {
      const std::vector<double> e = s.numbers("eye_center_mm");
      if (e.size() != 3 || !(e[0] >= 0.0 && e[1] >= 0.0 && e[2] >= 0.0))
        s.fail("eye_center_mm", "expected 3 numbers ≥ 0");
      u.sigma.eye_center_mm = Vec3(e[0], e[1], e[2]);
    }
  }
  return u;
}

}  // namespace hmd::sim
