// A frame's observation from exact labels (the gaze tests' tracker): the labels' pupil ellipse and
// its visible glints.
#pragma once

#include "hmd/calib/model_gaze.hpp"
#include "hmd/sim/labels.hpp"

namespace hmd::test {

inline calib::GazeObservation observe(const sim::Scene& truth) {
  const sim::Labels labels = sim::compute_labels(truth);
  calib::GazeObservation o;
  o.pupil = labels.pupil_ellipse.value();
  for (const sim::GlintLabel& g : labels.glints)
    if (g.position_px && !g.occluded) o.glints_px.push_back(*g.position_px);
  return o;
}

}  // namespace hmd::test
