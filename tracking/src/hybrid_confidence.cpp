// The hybrid detector's confidence: the probability that a fit is the pupil to within 5 px, a
// logistic model of what the image says of the fit (docs/tracking.md, "Confidence").
#include <cmath>

#include "hybrid.hpp"

namespace hmd::tracking::detail {
namespace {

// Learnt by scripts/train-pupil-confidence.py from rendered and perturbed frames, in the order of
// kConfidenceFeatureNames.
constexpr std::array<double, kConfidenceFeatures> kWeights = {17.5270, 12.6895, -5.3468, 2.9781, -5.4986, 7.4130, 0.6767, 0.8915, -0.0560};
constexpr double kBias = -18.7956;

}  // namespace

const std::array<const char*, kConfidenceFeatures> kConfidenceFeatureNames = {
    "support", "covered", "lid_covered", "coverage", "rms_px", "axis_ratio", "contrast", "log_size", "behind_lid"};

std::array<double, kConfidenceFeatures> confidence_features(const PupilFit& f) {
  const double lid = f.behind_lid ? 1.0 : 0.0;
  return {f.support, f.covered, lid * f.covered, f.coverage, std::min(f.rms_px, 2.0),
          f.ellipse.semi_minor / f.ellipse.semi_major, f.contrast, std::log(std::max(f.size, 1e-3)), lid};
}

double pupil_probability(const PupilFit& f) {
  const std::array<double, kConfidenceFeatures> x = confidence_features(f);
  double z = kBias;
  for (size_t i = 0; i < x.size(); ++i) z += kWeights[i] * x[i];
  return 1.0 / (1.0 + std::exp(-z));
}

}  // namespace hmd::tracking::detail
