// The display-correction jobs (docs/distortion.md): `hmdsim distortion` writes each eye's correction
// (the mesh file and a 16-bit EXR UV map per colour) from a headset scene, `hmdsim eval distortion`
// measures a correction against the exact trace of a headset.
#pragma once

#include <string>
#include <vector>

#include "hmd/calib/display_distortion.hpp"
#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

struct DistortionJob {
  std::vector<std::string> headsets;   ///< one scene per eye (one or two, of different sides)
  std::vector<std::string> overrides;  ///< --set, applied to each
  /// User files (calibrate gaze -o), each applied to the headset of its eye's side: the correction
  /// is traced from that user's eye (its centre, apex distance, cornea) instead of the headset's.
  std::vector<std::string> users;
  std::string output;                  ///< a directory: <eye>/distortion.json, <eye>/uv_{red,green,blue}.exr
  calib::DistortionOptions options;
};
StepReport build_distortion_job(const DistortionJob& job);

/// The files a correction of `eye` has in `dir`.
std::string distortion_file(const std::string& dir, const std::string& eye);

struct DistortionEvalJob {
  std::string correction;  ///< a distortion.json
  std::string headset;     ///< the headset it is used on (the exact trace's), e.g. the built one
  std::vector<std::string> overrides;
  std::string user;  ///< the user who wears it (calibrate gaze -o; empty: the headset's eye)
  std::string output;  ///< a directory for distortion_eval.json and the residual maps (empty: none)
  calib::DistortionEvalOptions options;
};
StepReport evaluate_distortion_job(const DistortionEvalJob& job);

/// An evaluation as JSON (the eval file's and the pipeline's form).
nlohmann::json distortion_evaluation_json(const calib::DistortionEvaluation& e);

}  // namespace hmd::workflow
