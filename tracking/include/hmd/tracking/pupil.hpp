// Pupil tracking in one eye-camera frame: the paper's tracker (Stengel et al. 2015 §5, Alg. 1–5;
// stengel.hpp has its stages) and the two baselines of its Table 2, Starburst (Li et al. 2005, as
// described in the COGAIN survey §3.1) and an auto-threshold/largest-blob detector.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "hmd/tracking/ellipse_fit.hpp"
#include "hmd/tracking/glints.hpp"
#include "hmd/tracking/pupil_shape.hpp"

namespace hmd::tracking {

enum class EyeState { kClosed, kVisible, kPartiallyOccluded, kNoPupil };
/// "closed", "visible", "partially_occluded", "no_pupil".
const char* to_string(EyeState state);

enum class TrackMethod { kHybrid, kStengel, kStarburst, kThreshold };
const char* to_string(TrackMethod method);
/// "hybrid", "stengel", "starburst" or "threshold"; nullopt otherwise.
std::optional<TrackMethod> parse_track_method(const std::string& name);

/// The paper's constants (§5) and the values it leaves open, named where chosen (docs/tracking.md).
struct StengelConstants {
  double gamma = 10.0;                       ///< Alg. 2 weight exponent
  int visibility_window_px = 70;             ///< Alg. 1: mean over this square around p̃ …
  double t_visibility = 0.4;                 ///< … above which the eye is closed
  double t_glint = 0.9;                      ///< Alg. 3: glint threshold t_G
  int glint_dilate_px = 2;                   ///< Alg. 3: the "slight" dilation of M_Glints (chosen)
  int roi_radius_px = 35;                    ///< Alg. 3: r (used for r1 and r2)
  int k_minmax = 13;                         ///< Alg. 3: opening kernel
  double tonal_low = 0.4, tonal_high = 0.7;  ///< Alg. 3: tonal band of m2
  double w1 = 1.0 / 3.0, w2 = 2.0 / 3.0;     ///< Alg. 3: θ = 0.5 (w1 m1 + w2 m2)
  double t_occlude = 0.3;                    ///< Alg. 1: θ below this is a visible pupil
  int histogram_bins = 64;                   ///< Alg. 4
  int histogram_median = 2;                  ///< Alg. 4: k_HistMedian, read as a radius (a 5-bin window)
  int segment_open_px = 5;     ///< Alg. 4: opening of the binarised pupil (Fig. 8d; size chosen)
  double hull_fraction = 0.7;  ///< Alg. 4: t_b
  /// Ours, not the paper's: the largest blob is chosen among those whose pixels fill at least this
  /// fraction of their hull, so the thin dark crescents at the limbus and lashes never win over a
  /// smaller but solid pupil (0 gives the paper's rule).
  double min_solidity = 0.5;
  double close_point_px = 5.0;  ///< Alg. 4: contour points closer than this are dropped
  /// Alg. 4, colinear points (chosen; stengel.hpp): the circle through a point and the points this
  /// many places away (15 px at the 5 px spacing, so that pixel steps do not look like bends) …
  int colinear_span = 3;
  /// … wider than this times the contour's half diagonal marks it colinear.
  double colinear_radius = 2.5;
  double ellipse_inlier_px = 1.0;  ///< Alg. 4/5 "Ellipse Fit": RANSAC inlier distance (chosen)
  /// RANSAC needs this fraction of the contour on its ellipse (chosen: a pupil half hidden by a lid
  /// joined to its dark margin leaves about a third of the contour on the pupil).
  double min_arc_fraction = 0.25;
  double unsharp_sigma_px = 4.0;  ///< Alg. 5: the Gaussian G of the unsharp mask (chosen)
  int k_min = 21;                 ///< Alg. 5: minimum-filter kernel (and the mask's re-growth)
  double t_pupil_base = 0.12;     ///< Alg. 5: t_Pupil = base + (‖p̃ − p_E‖ / diagonal)^0.5
  /// Ours, with a shape prior (TrackerOptions::shape_prior): the pupil radii a fit may have, mm
  /// (the physiological 2–8 mm diameters with 20 % margin below and 12 % above).
  double prior_min_radius_mm = 0.8, prior_max_radius_mm = 4.5;
  /// Ours, with a shape prior: a free fit whose inliers cover at least this share of it stands (a
  /// pupil that whole needs no model) …
  double free_fit_coverage = 0.8;
  /// … otherwise the fit is held to the prior's shape to within this (its two free entries; the
  /// prior's own error is below 0.01, and this allows for an eye about 1 mm off the headset's) …
  double prior_shape_sigma = 0.03;
  double prior_edge_sigma_px = 0.5;  ///< … against the contour's scatter about the edge
};

struct StarburstOptions {
  int rays = 18;                       ///< rays from the start point, evenly spaced
  double edge_threshold = 0.08;        ///< derivative along a ray that marks a feature (normalised / px)
  double secondary_spread_deg = 50.0;  ///< secondary rays return within ± this of the way back
  int secondary_rays = 6;              ///< per feature point
  double converge_px = 10.0;           ///< stop when the features' centre moves less than this
  int max_iterations = 10;
  double inlier_px = 1.5;  ///< RANSAC
  bool refine = true;      ///< the model-based refinement (Nelder–Mead on the edge contrast)
};

/// The default detector (`hybrid`, docs/tracking.md): sizes are fractions of the frame's smaller side,
/// grey levels fractions of the candidate's own pupil-to-surround step.
struct HybridOptions {
  double min_pupil_diameter = 0.04;  ///< smallest pupil sought, of the frame's smaller side
  double max_pupil_diameter = 0.45;  ///< largest
  int candidates = 5;                ///< dark regions examined, strongest centre-surround contrast first
  double min_candidate_contrast = 0.05;  ///< (ring − inner) / (ring + inner + 0.05) below this is no candidate
  double min_contrast = 0.03;        ///< surround − pupil (of the normalised frame) a pupil must show
  double smooth_sigma_px = 1.0;      ///< Gaussian before edges are located
  int rays = 32;                     ///< rays across the dark region's border (twice as many in the second pass)
  double rise_fraction = 0.2;        ///< a ray leaves the pupil where it rises by this share of surround − pupil
  double inlier_px = 1.0;            ///< edge points within this of the ellipse support it
  double min_arc_fraction = 0.3;     ///< RANSAC needs this share of the edge points on its ellipse
  double whole_support = 0.95;       ///< an outline supported this much is a whole pupil: no lid is sought
  double sure = 0.9;                 ///< a pupil of this confidence ends the search
  double lid_rms_ratio = 1.5;        ///< a lid is sought when the fit to all edges is this much worse than to part
  double covered_weight = 0.8;       ///< ranks the lid alternatives: a covered outline point against a supported one
  double min_confidence = 0.5;       ///< below this the frame is "no pupil"
  /// In a sequence, a pupil within 0.75 semi-major axes of the last one and of its axes to 25 % has
  /// its odds multiplied by e^track_prior (the track makes it likelier than one anywhere).
  double track_prior = 1.0;
};

struct TrackerOptions {
  TrackMethod method = TrackMethod::kHybrid;
  HybridOptions hybrid;
  StengelConstants stengel;
  StarburstOptions starburst;
  GlintOptions glints;
  /// p_E of Alg. 5: the image of the eyeball centre; lens_mask_centroid() of the mask when unset.
  std::optional<Vec2> eye_center_px;
  /// Ours, for the paper's tracker: the headset's pupil shape across the image. With it the pupil's
  /// contour is fitted by an ellipse of the shape the model predicts where the pupil is (centre and
  /// size free), which a short arc still determines; without it, by a free ellipse (the paper's).
  std::shared_ptr<const PupilShapePrior> shape_prior;
  /// Every method's ellipse must have at least this ellipse_support, or the frame is "no pupil".
  double min_confidence = 0.25;
  bool keep_candidates = false;  ///< hybrid: report every pupil weighed (PupilResult::candidates)
};

/// A pupil the hybrid detector weighed (TrackerOptions::keep_candidates): its ellipse, the features
/// its confidence model takes (docs/tracking.md, "Confidence") and that confidence.
struct PupilCandidate {
  Ellipse ellipse;
  std::vector<std::pair<std::string, double>> features;
  double confidence = 0.0;
};

struct PupilResult {
  EyeState state = EyeState::kNoPupil;
  std::optional<Ellipse> ellipse;  ///< set for kVisible and kPartiallyOccluded only
  /// [0, 1]. hybrid: the probability that the ellipse is the pupil to within 5 px (a logistic model
  /// of the fit's features); the other methods: the share of the ellipse on a dark-to-bright edge.
  double confidence = 0.0;
  std::vector<PupilCandidate> candidates;  ///< hybrid, with keep_candidates: every pupil weighed
  std::vector<Glint> glints;
  std::optional<Ellipse> glint_ring;
  std::optional<Vec2> approximate_px;     ///< Alg. 2's p̃ (Stengel) or the start point (Starburst)
  std::optional<double> occlusion_score;  ///< Alg. 3's θ (Stengel, open eyes)
  std::string note;                       ///< why there is no pupil, when there is none
  double seconds = 0.0;                   ///< wall time of track_pupil
};

/// Tracks one frame (normalised CV_32FC1 [0, 1]) within the lens mask (CV_8UC1, nonzero = lens, the
/// frame's size). The frame is gain-normalised first (normalise_exposure). Throws InputError when
/// the sizes or types differ.
PupilResult track_pupil(const cv::Mat& frame, const cv::Mat& lens_mask, const TrackerOptions& options = {});

/// Tracks the frames of one recording in order (`hmdsim track --sequence`; the hybrid method only):
/// each frame is searched first in a window round the last pupil found, with that pupil's size and
/// shape as one more hypothesis (a lid coming down keeps them); when that finds no sure pupil (a
/// saccade, a blink, a loss) the whole frame is searched as track_pupil does. The last pupil is
/// remembered through up to `kSequenceMemory` frames without one.
inline constexpr int kSequenceMemory = 25;
class PupilSequence {
 public:
  /// Throws InputError unless options.method is kHybrid.
  explicit PupilSequence(TrackerOptions options);
  PupilResult track(const cv::Mat& frame, const cv::Mat& lens_mask);

 private:
  TrackerOptions options_;
  std::optional<Ellipse> last_;
  int frames_without_ = 0;
};

/// The fraction of 64 points round the ellipse where the frame, averaged at 0.85, 0.9 and 0.95 of
/// the size, is darker than at 1.05, 1.1 and 1.15 by at least kSupportStep: how much of the fit the
/// image supports. (The rendered pupil–iris step is about 0.3 after normalise_exposure; random
/// texture of ±0.05 passes at fewer than 1 % of the points.)
inline constexpr float kSupportStep = 0.1f;
double ellipse_support(const cv::Mat& frame, const Ellipse& e);

/// One line of `hmdsim track` output (docs/tracking.md): image, method, state, ellipse, confidence,
/// glints, glint ring, time.
nlohmann::json to_json(const PupilResult& result, const std::string& image, TrackMethod method);

}  // namespace hmd::tracking
