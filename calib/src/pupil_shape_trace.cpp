#include "hmd/calib/pupil_shape_trace.hpp"

#include <optional>

#include <tbb/parallel_for.h>

#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/core/error.hpp"
#include "hmd/sim/labels.hpp"

namespace hmd::calib {

std::string PupilShapeOptions::validate() const {
  if (rotations < 20 || rotations > 100000) return "rotations: expected 20 … 100000";
  if (!(max_eccentricity_deg > 0.0 && max_eccentricity_deg <= 60.0))
    return "max_eccentricity_deg: expected (0, 60]";
  if (pupil_diameters_mm.empty()) return "pupil_diameters_mm: none given";
  for (double d : pupil_diameters_mm)
    if (!(d >= 1.0 && d <= 10.0)) return "pupil_diameters_mm: expected 1 … 10, got " + std::to_string(d);
  if (degree < 1 || degree > 8) return "degree: expected 1 … 8";
  return {};
}

std::vector<PupilShapeSample> trace_pupil_shapes(const sim::Scene& headset,
                                                 const PupilShapeOptions& options) {
  if (const std::string problem = options.validate(); !problem.empty())
    throw InputError("pupil shape prior: " + problem);
  const sim::Scene eye = without_eyelids(headset);
  const int n = options.rotations, sizes = static_cast<int>(options.pupil_diameters_mm.size());
  std::vector<std::optional<PupilShapeSample>> traced(static_cast<size_t>(n * sizes));
  sim::LabelOptions lo;
  lo.glints = false;
  tbb::parallel_for(0, n * sizes, [&](int k) {
    sim::Scene s = posed(eye, lut_rotation(k % n, n, options.max_eccentricity_deg));
    s.eye.pupil_radius = 0.5 * options.pupil_diameters_mm[static_cast<size_t>(k / n)];
    const sim::Labels labels = sim::compute_labels(s, lo);
    if (labels.pupil_ellipse && labels.pupil_in_image)
      traced[static_cast<size_t>(k)] = PupilShapeSample{labels.pupil_ellipse->center, s.eye.pupil_radius,
                                                        tracking::shape_of(*labels.pupil_ellipse, s.eye.pupil_radius)};
  });
  std::vector<PupilShapeSample> samples;
  for (const auto& s : traced)
    if (s) samples.push_back(*s);
  return samples;
}

PupilShapePrior build_pupil_shape_prior(const sim::Scene& headset, const PupilShapeOptions& options) {
  return PupilShapePrior(trace_pupil_shapes(headset, options), options.degree);
}

}  // namespace hmd::calib
