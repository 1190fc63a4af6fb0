#include "hmd/workflow/headset_step.hpp"

#include "hmd/core/error.hpp"
#include "hmd/sim/user_eye.hpp"
#include "hmd/workflow/camera_step.hpp"
#include "hmd/workflow/eye_step.hpp"
#include "hmd/workflow/lens_holder_step.hpp"
#include "hmd/workflow/lens_ior_step.hpp"
#include "hmd/workflow/lens_profile_step.hpp"
#include "hmd/workflow/pose_steps.hpp"

namespace hmd::workflow {

HeadsetReport calibrate_headset_step(const HeadsetStepOptions& o) {
  HeadsetReport r;
  sim::HeadsetCalibration& c = r.calibration;
  if (!o.camera.empty()) c.camera = read_camera_calibration(o.camera);
  if (!o.camera_pose.empty()) c.hmd_from_camera = read_camera_pose(o.camera_pose).first;
  if (!o.mirror.empty()) c.hmd_from_mirror = read_mirror_pose(o.mirror);
  if (!o.lens_profile.empty()) {
    const ProfiledLens lens = read_lens_profile_report(o.lens_profile);
    c.hmd_from_lens = lens.hmd_from_lens;
    c.lens_system_file = lens.system_file;
  }
  if (!o.lens_holder.empty()) c.hmd_from_lens = read_lens_holder_pose(o.lens_holder);
  if (!o.eye.empty()) c.eye_center = read_eye_position(o.eye);
  if (!o.user.empty()) c.user = sim::read_user_file(o.user);
  if (o.ior.size() > 2) throw ParameterError("ior", "give one or two IOR files (two wavelengths)");
  for (const std::string& path : o.ior) c.lens_ior.push_back(read_lens_ior(path));
  sim::write_calibrated_scene(o.nominal, c, o.output);
  nlohmann::json steps = nlohmann::json::object();
  for (const auto& [key, file] : {std::pair<const char*, const std::string&>{"camera", o.camera},
                                  {"camera_pose", o.camera_pose}, {"mirror", o.mirror},
                                  {"lens_profile", o.lens_profile}, {"lens_holder", o.lens_holder}, {"eye", o.eye},
                                  {"user", o.user}})
    steps[key] = file.empty() ? nlohmann::json(nullptr) : nlohmann::json(file);
  steps["ior"] = o.ior;
  r.document = {{"calibrated_headset", o.output}, {"nominal", o.nominal}, {"steps", steps}};
  r.lines.push_back("wrote " + o.output);
  return r;
}

}  // namespace hmd::workflow
