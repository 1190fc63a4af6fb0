// The parts of the hybrid pupil detector (internal header; docs/tracking.md, "The hybrid detector").
// Frames are CV_32FC1 in [0, 1] (gain-normalised); positions are frame pixels, pixel centres at
// integers; grey levels of the normalised frame.
#pragma once

#include <algorithm>
#include <array>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "hmd/tracking/pupil.hpp"

namespace hmd::tracking::detail {

/// A dark round region of the coarse search: centre and radius (px), and its centre-surround
/// contrast (ring − inner) / (ring + inner + 0.05).
struct Candidate {
  Vec2 center = Vec2::Zero();
  double radius_px = 0.0;
  double contrast = 0.0;
};

/// The coarse search (hybrid_candidates.cpp): the strongest dark round regions of the frame.
std::vector<Candidate> dark_candidates(const cv::Mat& frame, const HybridOptions& o);

/// A fitted pupil and what the image says of it.
struct PupilFit {
  Ellipse ellipse;
  double support = 0.0;     ///< share of the outline with the pupil's dark-to-bright step across it
  double covered = 0.0;     ///< share of the outline without it, where something bright covers the pupil
  double coverage = 0.0;    ///< share of 16 angular sectors with an edge point within 1 px of the ellipse
  double contrast = 0.0;    ///< (surround − pupil) / (surround + pupil) of the grey levels
  double rms_px = 0.0;      ///< of the edge points the fit used
  double size = 0.0;        ///< semi-major axis over the frame's smaller side
  bool behind_lid = false;  ///< fitted as partly covered: a run of edge points left out as a lid's line
  double confidence = 0.0;  ///< pupil_probability
};

// hybrid_edges.cpp: the image measurements.

/// Above this a pixel is taken for a glint: the paper's t_G (0.9 of the normalised frame, whose
/// brightest skin is at 0.75), or halfway from the surround to white where the surround is brighter.
inline double glint_threshold(double surround) { return std::max(0.9, surround + 0.5 * (1.0 - surround)); }

/// The q-quantile of the frame sampled on a grid (a twelfth of r1) in the annulus [r0, r1) round c.
double annulus_quantile(const cv::Mat& f, const Vec2& c, double r0, double r1, double q);
/// The sub-pixel distance along the ray from c in `dir` of the steepest dark-to-bright rise between
/// `from` and `to` px; nullopt when the rise over 4 px is below `min_step` or a glint (above
/// `glint_level`) lies within 3 px of it.
std::optional<double> edge_on_ray(const cv::Mat& smooth, const Vec2& c, const Vec2& dir, double from, double to,
                                  double min_step, double glint_level);
/// How far along the ray the frame first rises above `level` and stays there for a pixel, within
/// `max_rho` px; glints (above `glint_level`) are stepped over. nullopt when it never does, or a
/// glint lies where it does.
std::optional<double> first_rise(const cv::Mat& smooth, const Vec2& c, const Vec2& dir, double max_rho, double level,
                                 double glint_level);
/// The edges on `rays` rays from e's centre, each searched within `band_px` of e.
std::vector<Vec2> edges_across(const cv::Mat& smooth, const Ellipse& e, int rays, double band_px, double min_step,
                               double glint_level);
/// The share of `sectors` equal sectors of angle round `center` that hold one of the points.
double angular_coverage(const std::vector<Vec2>& points, const Vec2& center, int sectors);

/// What the image says of an ellipse's outline at 64 points: the share that rises from dark inside
/// to bright outside (supported; the step at least 0.35 of the outline's upper-quartile step,
/// 0.15 (S − P) and 0.02), and the share that does not while the inside is not pupil-dark either
/// (above P + ½(S − P)), as where a lid covers the pupil. Points with a glint across the outline
/// are left out of both.
struct Outline {
  double supported = 0.0, covered = 0.0;
};
Outline outline_evidence(const cv::Mat& smooth, const Ellipse& e, double pupil, double surround);

// hybrid_fit.cpp: the fits.

/// The final fit from a first one: twice, edges within 3 px of it, those within 1.5 px refitted
/// (freely, or with `shape`'s axes and angle); then its outline's evidence and confidence.
PupilFit refine(const cv::Mat& smooth, double frame_side, EllipseFit fit, std::vector<Vec2> points, double pupil,
                double surround, bool behind_lid, const Ellipse* shape, const HybridOptions& o);
/// The pupils at a candidate: the fit to the edges of the dark region there, the same with a lid's
/// line left out (when the outline is partly unsupported), and with `previous` (the last frame's
/// pupil) the fit of its shape to these edges. Empty with `why` set when there is no pupil.
std::vector<PupilFit> fit_candidate(const cv::Mat& smooth, double frame_side, const Candidate& cand,
                                    const Ellipse* previous, const HybridOptions& o, std::string& why);

// hybrid_confidence.cpp: the confidence model.

inline constexpr int kConfidenceFeatures = 9;
extern const std::array<const char*, kConfidenceFeatures> kConfidenceFeatureNames;
std::array<double, kConfidenceFeatures> confidence_features(const PupilFit& f);
/// The probability that a fit is the pupil to within 5 px: logistic in confidence_features, the
/// weights learnt by scripts/train-pupil-confidence.py.
double pupil_probability(const PupilFit& f);

}  // namespace hmd::tracking::detail
