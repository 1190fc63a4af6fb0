// The stages of the paper's pupil tracker (Stengel et al. 2015 §5), exposed for tests and tools.
// Frames are normalised CV_32FC1 in [0, 1]; masks CV_8UC1, 255 inside and 0 outside (as
// load_lens_mask and track_pupil make them), so that the stages AND with them directly.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "hmd/tracking/pupil.hpp"

namespace hmd::tracking {

/// Alg. 2: the mean position of the mask's pixels weighted by (1 − I)^γ; nullopt for an empty mask.
std::optional<Vec2> approximate_pupil_position(const cv::Mat& frame, const cv::Mat& mask, double gamma);

/// Alg. 1, line 2: the mean intensity over the square window (clipped to the frame) centred on p.
double window_mean(const cv::Mat& frame, const Vec2& p, int window_px);

struct Occlusion {
  double m1 = 0.0;     ///< lashes: mean normalised |opening − image| in the ROI
  double m2 = 0.0;     ///< non-pupil: mean tonal-band value in the ROI
  double theta = 0.0;  ///< 0.5 (w1 m1 + w2 m2)
};
/// Alg. 3 around p̃.
Occlusion pupil_occlusion(const cv::Mat& frame, const cv::Mat& mask, const Vec2& p,
                          const StengelConstants& c);

/// Alg. 4, lines 2–4: the histogram (bins over [0, 1]) of `bright_pupil` inside the mask, median
/// filtered, and the grey value (a bin's lower edge) of its brightest local minimum: the valley below
/// the brightest peak. nullopt when the histogram has no such valley.
std::optional<double> brightest_local_minimum(const cv::Mat& bright_pupil, const cv::Mat& mask, int bins,
                                              int median_radius);

/// Alg. 4, line 12: drops points closer than `min_distance_px` to the previous kept point.
std::vector<Vec2> remove_close_points(const std::vector<Vec2>& contour, double min_distance_px);
/// Alg. 4, line 13, our reading: a point of the closed contour is colinear when the circle through
/// it and the points `span` places before and after it is wider than `radius_factor` times half the
/// diagonal of the contour's bounding box. That half diagonal is √(a² + b²) for a whole ellipse, whose
/// flattest curvature radius is a²/b, so a factor of 2.5 keeps every point of any ellipse with an
/// axis ratio above 0.38, while lid lines and the lens rim (radii several times the pupil's) go.
std::vector<Vec2> remove_colinear_points(const std::vector<Vec2>& contour, int span, double radius_factor);

/// The shape prior for stages working on a frame cropped at `offset` (track_pupil crops to the lens
/// mask's box): shapes are looked up at p + offset.
struct CroppedShapePrior {
  const PupilShapePrior& prior;
  Vec2 offset = Vec2::Zero();
};

/// Alg. 4 and Alg. 5: the fitted pupil, or nullopt with `note` saying why not. With `prior`, the
/// contour is fitted by the prior's shape (TrackerOptions::shape_prior).
std::optional<Ellipse> detect_visible_pupil(const cv::Mat& frame, const cv::Mat& mask,
                                            const StengelConstants& c, std::string& note,
                                            const CroppedShapePrior* prior = nullptr);
/// Alg. 5's t_Pupil takes ‖p̃ − p_E‖ in units of `frame_diagonal_px` (the whole frame's).
std::optional<Ellipse> detect_occluded_pupil(const cv::Mat& frame, const cv::Mat& mask, const Vec2& p,
                                             const Vec2& eye_center_px, double frame_diagonal_px,
                                             const StengelConstants& c, std::string& note,
                                             const CroppedShapePrior* prior = nullptr);

}  // namespace hmd::tracking
