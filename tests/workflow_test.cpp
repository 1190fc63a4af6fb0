// hmd::workflow under the CLI: each calibration step's command prints exactly the summary the typed
// call returns (or its document with --json) and writes the same file, so `apps/` adds nothing but
// flags and printing (issue: "the CLI's outputs stay byte-identical").
#include <cstdio>
#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/workflow/camera_step.hpp"
#include "hmd/workflow/capture.hpp"
#include "hmd/workflow/headset_step.hpp"
#include "hmd/workflow/lens_holder_step.hpp"
#include "hmd/workflow/lens_ior_step.hpp"
#include "hmd/workflow/lens_profile_step.hpp"
#include "hmd/workflow/pose_steps.hpp"
#include "test_support.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;

const std::string kScene = test::source_path("scenes/stengel2015.json");

/// The command's standard output (and its exit status in `status`).
std::string run_cli(const std::string& arguments, int* status) {
  const std::string command = std::string(HMDSIM_CLI) + " " + arguments + " 2>/dev/null";
  std::FILE* pipe = ::popen(command.c_str(), "r");
  std::string out;
  char buffer[4096];
  for (size_t n; pipe && (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
  *status = pipe ? ::pclose(pipe) : -1;
  return out;
}

/// Wall-clock times ("0.13 s", "\"seconds\": 0.127") are the only thing that may differ between runs.
std::string without_times(const std::string& text) {
  static const std::regex seconds(R"(\b[0-9]+(\.[0-9]+)? s\b)"), field(R"("seconds": [0-9.e+-]+)");
  return std::regex_replace(std::regex_replace(text, seconds, "T s"), field, "\"seconds\": T");
}

std::string joined(const StepReport& r) {
  std::string s;
  for (const std::string& line : r.lines) s += line + "\n";
  return s;
}

/// The step run as a typed call and as the command: the same lines, the same file, and with
/// --json the same document.
void expect_cli_is_library(const StepReport& library, const std::string& file, const std::string& arguments) {
  const std::string written = core::read_file(file);
  int status = 0;
  const std::string printed = run_cli(arguments, &status);
  ASSERT_EQ(status, 0) << arguments;
  EXPECT_EQ(without_times(printed), without_times(joined(library))) << arguments;
  EXPECT_EQ(without_times(core::read_file(file)), without_times(written)) << arguments;
  const std::string json = run_cli(arguments + " --json", &status);
  ASSERT_EQ(status, 0) << arguments << " --json";
  EXPECT_EQ(without_times(json), without_times(library.document.dump(2) + "\n")) << arguments;
}

TEST(WorkflowCli, EveryCalibrationStepPrintsAndWritesWhatItsTypedCallReturns) {
  const std::string dir = test::private_temp_dir() + "workflow/";
  fs::create_directories(dir);
  const auto at = [&](const std::string& name) { return dir + name; };
  sim::PlanarTarget target;
  target.kind = sim::PlanarTarget::Kind::circles;
  target.columns = 11;
  target.rows = 8;
  target.pitch = 3.5;
  target.circle_radius = 1.0;
  capture_camera_step({kScene, {}, at("camera"), 1}, target, 6, true);
  sim::PlanarTarget placed = target;
  placed.pitch = placed.circle_radius = 0.0;
  capture_placed_step({kScene, {}, at("camera-pose"), 1}, placed, "camera-pose", 1);
  capture_placed_step({kScene, {}, at("mirror"), 1}, placed, "mirror", 1);
  sim::LensScanOptions scan;
  scan.points = 4000;
  capture_lens_scan_step({kScene, {}, at("scan.ply"), 1}, scan);
  capture_ior_step({kScene, {}, at("ior"), 1}, 830.0, {20.0, 50.0}, 60.0);
  capture_lens_holder_step({kScene, {}, at("holder"), 1}, 1, 2, true);

  CameraStepOptions camera;
  camera.inputs = {at("camera")};
  camera.output = at("camera.json");
  expect_cli_is_library(calibrate_camera_step(camera), camera.output,
                        "calibrate camera " + at("camera") + " -o " + camera.output);
  const PoseStepOptions pose{at("camera-pose"), camera.output, "", at("pose.json"), ""};
  expect_cli_is_library(calibrate_camera_pose_step(pose), pose.output,
                        "calibrate camera-pose " + pose.capture + " --camera " + pose.camera + " -o " + pose.output);
  const PoseStepOptions mirror{at("mirror"), camera.output, pose.output, at("mirror.json"), ""};
  expect_cli_is_library(calibrate_mirror_step(mirror), mirror.output,
                        "calibrate mirror " + mirror.capture + " --camera " + mirror.camera + " --camera-pose " +
                            mirror.camera_pose + " -o " + mirror.output);
  LensProfileStepOptions profile;
  profile.cloud = at("scan.ply");
  profile.output = at("lens.json");
  profile.report = at("lens_report.json");
  profile.truth = kScene;
  expect_cli_is_library(calibrate_lens_profile_step(profile), profile.report,
                        "calibrate lens-profile " + profile.cloud + " -o " + profile.output + " --report " +
                            profile.report + " --truth " + kScene);
  LensIorStepOptions ior;
  ior.capture = at("ior");
  ior.camera = camera.output;
  ior.lens = profile.output;
  ior.output = at("ior.json");
  expect_cli_is_library(calibrate_lens_ior_step(ior), ior.output,
                        "calibrate ior " + ior.capture + " --camera " + ior.camera + " --lens " + ior.lens + " -o " +
                            ior.output);
  LensHolderStepOptions holder;
  holder.capture = at("holder");
  holder.nominal = kScene;
  holder.camera = camera.output;
  holder.camera_pose = pose.output;
  holder.mirror = mirror.output;
  holder.output = at("holder.json");
  expect_cli_is_library(calibrate_lens_holder_step(holder), holder.output,
                        "calibrate lens-holder " + holder.capture + " --nominal " + kScene + " --camera " +
                            holder.camera + " --camera-pose " + holder.camera_pose + " --mirror " + holder.mirror +
                            " -o " + holder.output);
  HeadsetStepOptions headset;
  headset.nominal = kScene;
  headset.output = at("headset.json");
  headset.camera = camera.output;
  headset.camera_pose = pose.output;
  headset.mirror = mirror.output;
  headset.lens_profile = profile.report;
  headset.lens_holder = holder.output;
  headset.ior = {ior.output};
  const HeadsetReport h = calibrate_headset_step(headset);
  const std::string written = core::read_file(headset.output);
  int status = 0;
  EXPECT_EQ(run_cli("calibrate headset " + kScene + " -o " + headset.output + " --camera " + camera.output +
                        " --camera-pose " + pose.output + " --mirror " + mirror.output + " --lens-profile " +
                        profile.report + " --lens-holder " + holder.output + " --ior " + ior.output,
                    &status),
            joined(h));
  EXPECT_EQ(status, 0);
  EXPECT_EQ(core::read_file(headset.output), written);
}

}  // namespace
}  // namespace hmd::workflow
