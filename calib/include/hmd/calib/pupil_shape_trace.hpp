// Tracing the apparent pupil's shape through the headset model, for the tracker's shape prior
// (tracking::PupilShapePrior; docs/tracking.md, "Shape prior"). Pixels; pupil sizes in mm.
#pragma once

#include <string>
#include <vector>

#include "hmd/sim/scene.hpp"
#include "hmd/tracking/pupil_shape.hpp"

namespace hmd::calib {

using tracking::PupilShapePrior;
using tracking::PupilShapeSample;

struct PupilShapeOptions {
  int rotations = 400;                 ///< eye rotations traced: the gaze LUT's Vogel spiral …
  double max_eccentricity_deg = 40.0;  ///< … over this disc of optical-axis angles
  /// … each with pupils of these diameters (the shape at the lens's edge depends on the size).
  std::vector<double> pupil_diameters_mm{2.0, 5.0, 8.0};
  int degree = 4;  ///< of the polynomials in the image position (quadratic in the pupil's radius)
  std::string validate() const;  ///< empty, or what is wrong
};

/// The headset's pupil (its eyelids left out) traced over the rotations; a pupil is left out unless
/// every edge point has a path and lies on the sensor (sim::Labels::pupil_in_image). Edge points
/// beyond the lens rim are traced through the widened lens, as the labels do.
std::vector<PupilShapeSample> trace_pupil_shapes(const sim::Scene& headset, const PupilShapeOptions& options);
/// trace_pupil_shapes then the fit. Throws InputError when too few rotations give a pupil.
PupilShapePrior build_pupil_shape_prior(const sim::Scene& headset, const PupilShapeOptions& options = {});

}  // namespace hmd::calib
