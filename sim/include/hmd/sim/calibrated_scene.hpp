// The calibrated headset file: the nominal headset scene with the calibration steps' results put in
// (docs/calibration.md, "The calibrated headset"). The LUT builder and every other command read it
// like any scene.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmd/sim/scene.hpp"
#include "hmd/sim/user_eye.hpp"

namespace hmd::sim {

struct HeadsetCalibration {
  std::optional<optics::Camera> camera;             ///< step 1: intrinsics and distortion
  std::optional<Pose> hmd_from_camera;              ///< step 2
  std::optional<Pose> hmd_from_mirror;              ///< step 2 (its tilt about y and centre are kept)
  std::optional<std::string> lens_system_file;      ///< step 3: the fitted lens (hmdsim.system/1)
  std::optional<Pose> hmd_from_lens;                ///< step 3
  std::vector<std::pair<double, double>> lens_ior;  ///< step 4: (wavelength nm, n), one or two
  std::optional<Vec3> eye_center;                   ///< step 6: the eye's rotation centre, HMD mm
  /// The user calibration: the user's kappa, cornea and apex distance, and its eye centre (which
  /// replaces step 6's: it was fitted with the user's own cornea).
  std::optional<UserEye> user;
};

/// The lens medium the IORs describe: a constant for one, a Cauchy curve n = A + B/λ² through two
/// (λ in µm), as a scene's `headset.lens.medium` object.
nlohmann::json lens_medium_json(const std::vector<std::pair<double, double>>& lens_ior);

/// Writes `output` (atomically): the scene at `nominal` with every value `c` holds replacing the
/// nominal one, the files it names made relative to `output`'s directory, and a description of what
/// was calibrated. The result is loaded back before it is written, so a file that does not validate
/// is never written (InputError naming the field).
void write_calibrated_scene(const std::string& nominal, const HeadsetCalibration& c,
                            const std::string& output);

}  // namespace hmd::sim
