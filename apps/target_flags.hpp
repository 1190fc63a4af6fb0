// The target flags of `capture camera|camera-pose|mirror` and `calibrate camera`.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "hmd/sim/target_capture.hpp"

namespace hmd::app {

/// A pitch or radius of 0 takes the step's default: 3.5 mm and 1 mm for the camera step; for
/// camera-pose and mirror, a pitch that makes the board span half the image, and a radius of 0.28
/// pitch.
struct TargetFlags {
  std::string pattern = "circles", grid = "11x8";
  double pitch_mm = 0.0, circle_radius_mm = 0.0;

  void add(CLI::App* command);
  /// True when any of the flags was given on `command`'s line.
  static bool given(const CLI::App* command);
  /// `placed`: for camera-pose and mirror, where a pitch of 0 stays 0 for the capture to choose.
  /// Throws InputError naming the flag.
  sim::PlanarTarget target(bool placed = false) const;
};

}  // namespace hmd::app
