// The three detectors behind track_pupil (internal header). Each gets the gain-normalised frame and
// returns state, ellipse and note; track_pupil adds glints, confidence and time.
#pragma once

#include <opencv2/core.hpp>

#include "hmd/tracking/pupil.hpp"
#include "hmd/tracking/stengel.hpp"

namespace hmd::tracking::detail {

PupilResult track_stengel(const cv::Mat& frame, const cv::Mat& mask, const Vec2& eye_center_px,
                          double frame_diagonal_px, const StengelConstants& c,
                          const CroppedShapePrior* prior);
PupilResult track_starburst(const cv::Mat& frame, const cv::Mat& mask, const StarburstOptions& o,
                            double glint_threshold);
PupilResult track_threshold(const cv::Mat& frame, const cv::Mat& mask);
/// The default detector; sets its own confidence (HybridOptions). With `previous` (the last frame's
/// pupil, in this frame's coordinates) it looks there first.
PupilResult track_hybrid(const cv::Mat& frame, const cv::Mat& mask, const HybridOptions& o, bool keep_candidates,
                         const Ellipse* previous);

}  // namespace hmd::tracking::detail
