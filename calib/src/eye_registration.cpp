#include "hmd/calib/eye_registration.hpp"

#include <cmath>

#include "hmd/core/error.hpp"

namespace hmd::calib {

Eigen::Matrix2d display_from_image_step(const sim::Scene& model, const LutBuildOptions& options) {
  const sim::Scene optics = without_eyelids(model);
  Eigen::Matrix2d pupil, screen;
  for (int k = 0; k < 2; ++k) {
    std::optional<gaze_lut::GazeLutSample> s[2];
    for (int side = 0; side < 2; ++side) {
      const double d = side == 0 ? 0.5 : -0.5;
      std::string why;
      s[side] = trace_gaze_sample(posed(optics, {k == 0 ? d : 0.0, k == 1 ? d : 0.0}), options, why);
      if (!s[side])
        throw InputError("the registration's marker step: the model's eye " + why + " near straight ahead");
    }
    pupil.col(k) = s[0]->pupil_px - s[1]->pupil_px;
    screen.col(k) = s[0]->screen_px - s[1]->screen_px;
  }
  return screen * pupil.inverse();
}

std::string RegistrationOptions::validate() const {
  if (!(alpha > 0.0 && alpha <= 2.0)) return "alpha must lie in (0, 2]";
  if (!(tolerance_px > 0.0)) return "the tolerance must be > 0 px";
  if (max_iterations < 1 || max_iterations > 200) return "iterations must be 1 to 200";
  return "";
}

Registration register_eye(const std::function<std::optional<GlintFeatures>(const Vec2&, int)>& look,
                          const Eigen::Matrix2d& display_from_image, const Vec2& start_px,
                          const RegistrationOptions& options) {
  if (const std::string why = options.validate(); !why.empty()) throw InputError("registration: " + why);
  Registration out;
  Vec2 marker = start_px;
  for (int i = 0; i < options.max_iterations; ++i) {
    RegistrationStep step{marker, look(marker, i)};
    out.steps.push_back(step);
    if (!step.features) break;
    const Vec2 miss = step.features->glint_center_px - step.features->pupil_center_px;
    if (miss.norm() < options.tolerance_px) {
      out.converged = true;
      break;
    }
    marker += options.alpha * display_from_image * miss;
  }
  return out;
}


}  // namespace hmd::calib
