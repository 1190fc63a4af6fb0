// A user's eye (docs/gaze.md, "User calibration"): what differs between people and the user
// calibration fits (kappa, the anterior cornea, the rotation centre's depth behind the apex) and
// where the eye sat in the headset, with 1σ; its file hmdsim.user/1 and how a scene takes it on.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "hmd/sim/scene.hpp"

namespace hmd::sim {

inline constexpr const char* kUserFormat = "hmdsim.user/1";

struct UserEye {
  std::string side = "right";
  double kappa_horizontal_deg = 5.0, kappa_vertical_deg = 1.5;  ///< + nasal, up (as Eye)
  double cornea_radius_mm = 7.8;                                ///< anterior vertex radius
  double cornea_conic = 0.0;                                    ///< anterior conic constant k
  double apex_distance_mm = 13.5;                               ///< rotation centre to corneal apex
  Vec3 eye_center_in_hmd = Vec3::Zero();                        ///< rotation centre at calibration, mm
  struct Sigma {  ///< 1σ, the same units (0: not fitted)
    double kappa_horizontal_deg = 0.0, kappa_vertical_deg = 0.0, cornea_radius_mm = 0.0, cornea_conic = 0.0,
           apex_distance_mm = 0.0;
    Vec3 eye_center_mm = Vec3::Zero();
  } sigma;
};

/// The population a user is drawn from (docs/calibration.md, "Users"): independent normals, mean
/// and 1σ, each draw kept within ±3σ.
struct UserPopulation {
  double kappa_horizontal_deg = 5.0, kappa_horizontal_sd = 1.5;
  double kappa_vertical_deg = 1.5, kappa_vertical_sd = 1.0;
  double cornea_radius_mm = 7.8, cornea_radius_sd = 0.25;
  double eyeball_radius_mm = 12.0, eyeball_radius_sd = 0.4;
};

/// A user drawn for `seed`: `eye`'s values with kappa, anterior cornea radius and eyeball size
/// drawn; the apex distance moves with the eyeball radius (their difference kept, as with_user);
/// the seat and the cornea's conic stay.
UserEye draw_user(const Eye& eye, std::uint64_t seed, const UserPopulation& population = {});

/// A scene eye's values as a UserEye (σ 0): the model user.
UserEye user_of(const Eye& eye);
/// The scene with its eye given the user's kappa, anterior cornea, apex distance and centre. The
/// eyeball's radius moves with the apex distance (their difference kept: a larger eye has its
/// centre deeper). Throws InputError when the sides differ or the cornea no longer meets the eyeball.
Scene with_user(const Scene& scene, const UserEye& user);

/// with_user with the user read from a hmdsim.user/1 file (errors name the file).
Scene with_user_file(const Scene& scene, const std::string& path);

/// Why the user's values are not a human eye's (kappa within ±15°, cornea_anterior_radius_mm 6.5–9.5,
/// cornea_conic −1…0.3, apex_distance_mm 10–17): the first field outside and its range, or "".
std::string user_range_problem(const UserEye& user);

/// The file's members (format, side, the values, "sigma"); a writer adds its own (the fit's report).
nlohmann::json user_json(const UserEye& user);
/// Reads a hmdsim.user/1 file, every value checked (user_range_problem). InputError naming the
/// file and field.
UserEye read_user_file(const std::string& path);

}  // namespace hmd::sim
