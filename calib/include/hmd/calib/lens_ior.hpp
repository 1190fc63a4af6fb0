// Step 4 of the headset calibration (paper §4.1, "Refractive index"): the lens's IOR at one wavelength
// by analysis-by-synthesis. The captures show a ring pattern through the lens at known distances; the
// apparent radius of each ring edge is measured (ellipse fits to its contour) and compared with the
// radius an exact ray trace through the lens predicts for a candidate IOR; NLopt (bounded) finds the
// IOR that fits best. The lens geometry comes from step 3, the camera from step 1.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "hmd/sim/ior_bench.hpp"

namespace hmd::calib {

/// The mean radius (px, about its fitted centre) of every closed ring-edge contour in the image that is
/// centred within 20 px of the principal point, smallest first.
std::vector<double> measure_ring_radii(const cv::Mat& grey, const optics::Camera& camera);

/// The apparent radius (px) of the pattern's edge `edge` for a lens chain: the mean over 8 azimuths of
/// the image radius whose ray meets the pattern at that edge's radius. Empty when the edge is not seen
/// through the lens at some azimuth.
std::optional<double> model_ring_radius(const sim::IorBench& bench, const optics::System& lens,
                                        const optics::Chain& chain, int edge);

struct IorView {
  sim::IorBench bench;
  std::vector<double> measured_px;  ///< measure_ring_radii of its image
};

struct IorFitOptions {
  double min_ior = 1.3, max_ior = 1.9;
  std::string validate() const;
};

struct IorFit {
  double ior = 0.0;
  double stddev = 0.0;  ///< from the residual variance and the radii's sensitivity to the IOR
  double rms_px = 0.0;  ///< of the matched edges' radius residuals
  int edges = 0;        ///< matched over all views
  int evaluations = 0;  ///< objective evaluations (each a set of ray-traced syntheses)
  double seconds = 0.0;
};

/// Fits the IOR at `wavelength_nm`. Measured radii are matched to the pattern's edges in order from
/// the centre, the outermost left out (it may be the lens rim against the black holder); an IOR at
/// which a matched edge would not be seen costs a 1000 px miss. Throws InputError without edges.
IorFit fit_lens_ior(const std::vector<IorView>& views, const optics::System& lens, double wavelength_nm,
                    const IorFitOptions& options = {});

}  // namespace hmd::calib
