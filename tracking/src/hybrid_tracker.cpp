// The default pupil detector (`--method hybrid`, docs/tracking.md): dark round regions found by a
// coarse centre-surround search (after Pupil Labs' detector), each fitted through sub-pixel edges
// on rays across its border with a lid's line allowed for (after PuRe's edge selection), and the
// fits weighed by a learnt confidence. Every grey level is relative to the candidate's own pupil
// and surround, so a grey pupil behind veiling light is found as a black one is.
#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "hmd/tracking/stengel.hpp"
#include "hmd/core/check.hpp"
#include "hybrid.hpp"
#include "pupil_methods.hpp"

namespace hmd::tracking::detail {
namespace {

/// Rows and columns at the frame's border that are flat and far from their inner neighbour (a black
/// first row from a video grabber, a dead column) take the neighbour's values.
void repair_border(cv::Mat& f) {
  const auto flat_row = [&](int y, int inner) {
    cv::Scalar mean, sd, mean_in, sd_in;
    cv::meanStdDev(f.row(y), mean, sd);
    cv::meanStdDev(f.row(inner), mean_in, sd_in);
    return sd[0] < 2.0 / 255.0 && std::abs(mean[0] - mean_in[0]) > 4.0 / 255.0;
  };
  const auto flat_col = [&](int x, int inner) {
    cv::Scalar mean, sd, mean_in, sd_in;
    cv::meanStdDev(f.col(x), mean, sd);
    cv::meanStdDev(f.col(inner), mean_in, sd_in);
    return sd[0] < 2.0 / 255.0 && std::abs(mean[0] - mean_in[0]) > 4.0 / 255.0;
  };
  for (int k = 2; k >= 0 && f.rows > 8; --k) {
    if (flat_row(k, k + 1)) f.row(k + 1).copyTo(f.row(k));
    if (flat_row(f.rows - 1 - k, f.rows - 2 - k)) f.row(f.rows - 2 - k).copyTo(f.row(f.rows - 1 - k));
  }
  for (int k = 2; k >= 0 && f.cols > 8; --k) {
    if (flat_col(k, k + 1)) f.col(k + 1).copyTo(f.col(k));
    if (flat_col(f.cols - 1 - k, f.cols - 2 - k)) f.col(f.cols - 2 - k).copyTo(f.col(f.cols - 1 - k));
  }
}

}  // namespace

PupilResult track_hybrid(const cv::Mat& frame, const cv::Mat& mask, const HybridOptions& o, bool keep_candidates,
                         const Ellipse* previous) {
  PupilResult result;
  const double frame_side = std::min(frame.cols, frame.rows);
  std::optional<PupilFit> best;
  const auto weigh = [&](PupilFit fit, const Vec2& shift) {
    fit.ellipse.center += shift;
    // The track's prior: a pupil where the last one was, of its size, is likelier than elsewhere.
    if (previous && (fit.ellipse.center - previous->center).norm() < 0.75 * previous->semi_major &&
        std::abs(fit.ellipse.semi_major / previous->semi_major - 1.0) < 0.25 &&
        std::abs(fit.ellipse.semi_minor / previous->semi_minor - 1.0) < 0.25) {
      const double p = std::clamp(fit.confidence, 1e-9, 1.0 - 1e-9);
      fit.confidence = 1.0 / (1.0 + (1.0 - p) / p * std::exp(-o.track_prior));
    }
    if (keep_candidates) {
      PupilCandidate c;
      c.ellipse = fit.ellipse;
      const std::array<double, kConfidenceFeatures> x = confidence_features(fit);
      for (int i = 0; i < kConfidenceFeatures; ++i)
        c.features.emplace_back(kConfidenceFeatureNames[static_cast<size_t>(i)], x[static_cast<size_t>(i)]);
      c.confidence = fit.confidence;
      result.candidates.push_back(c);
    }
    if (!best || fit.confidence > best->confidence) best = fit;
  };
  const auto finish = [&]() {
    HMD_CHECK(best, "a result needs a fit");
    result.ellipse = best->ellipse;
    result.confidence = best->confidence;
    result.state = best->support >= 0.85 && !best->behind_lid ? EyeState::kVisible : EyeState::kPartiallyOccluded;
    return result;
  };
  const bool within_lens = static_cast<size_t>(cv::countNonZero(mask)) < mask.total();
  // The frame as the detector sees it: the border repaired, and outside the lens the level of the
  // bright skin, so that no dark region is found there.
  const auto prepare = [&](const cv::Rect& area) {
    cv::Mat f = frame(area).clone();
    repair_border(f);
    if (within_lens) {
      double top = 0.0;
      cv::minMaxLoc(f, nullptr, &top, nullptr, nullptr, mask(area));
      f.setTo(cv::Scalar(0.8 * top), mask(area) == 0);
    }
    return f;
  };
  std::string why = "no dark, round region in the frame";
  // In a sequence, the last frame's pupil is looked for first, in a window round it: refined where
  // it was (a fixation), else found from the dark region there (a small saccade). A pupil found
  // there, of at least the confidence a single frame needs, ends the search.
  if (previous) {
    const double reach = 2.5 * std::max(previous->semi_major, 4.0) + 8.0;
    const cv::Rect window = cv::Rect(static_cast<int>(previous->center.x() - reach),
                                     static_cast<int>(previous->center.y() - reach), static_cast<int>(2 * reach) + 1,
                                     static_cast<int>(2 * reach) + 1) &
                            cv::Rect(0, 0, frame.cols, frame.rows);
    if (window.width > 8 && window.height > 8) {
      const Vec2 shift(window.x, window.y);
      cv::Mat smooth;
      cv::GaussianBlur(prepare(window), smooth, cv::Size(), o.smooth_sigma_px);
      Ellipse last = *previous;
      last.center -= shift;
      const double r = std::sqrt(last.semi_major * last.semi_minor);
      const double pupil = annulus_quantile(smooth, last.center, 0.0, 0.6 * r, 0.1);
      const double surround = annulus_quantile(smooth, last.center, 1.4 * r, 2.2 * r, 0.5);
      if (surround - pupil >= o.min_contrast) {
        EllipseFit start;
        start.ellipse = last;
        weigh(refine(smooth, frame_side, start, {}, pupil, surround, false, nullptr, o), shift);
      }
      if (!best || best->confidence < o.min_confidence)
        for (const PupilFit& fit : fit_candidate(smooth, frame_side, {last.center, r, 1.0}, &last, o, why)) weigh(fit, shift);
      if (best && best->confidence >= o.min_confidence) return finish();
    }
  }
  const cv::Mat f = prepare(cv::Rect(0, 0, frame.cols, frame.rows));
  cv::Mat smooth;
  cv::GaussianBlur(f, smooth, cv::Size(), o.smooth_sigma_px);
  const std::vector<Candidate> candidates = dark_candidates(smooth, o);
  for (const Candidate& c : candidates) {
    std::string reason;
    const std::vector<PupilFit> fits = fit_candidate(smooth, frame_side, c, previous, o, reason);
    if (fits.empty() && !best) why = reason;
    for (const PupilFit& fit : fits) weigh(fit, Vec2::Zero());
    if (best && best->confidence >= o.sure) break;  // look no further
  }
  // Inside a headset's lens (a lens mask), the paper's segmentation (Alg. 4) proposes one more
  // pupil when no dark blob's is likely: where a lid's dark margin joins the pupil, it finds the
  // pupil that the blobs' rays do not.
  if (within_lens && (!best || best->confidence < 0.5)) {
    std::string note;
    if (const std::optional<Ellipse> e = detect_visible_pupil(f, mask, StengelConstants{}, note)) {
      const double pupil = annulus_quantile(smooth, e->center, 0.0, 0.6 * e->semi_minor, 0.1);
      const double surround = annulus_quantile(smooth, e->center, 1.4 * e->semi_major, 2.2 * e->semi_major, 0.5);
      if (surround - pupil >= o.min_contrast) {
        EllipseFit start;
        start.ellipse = e;
        weigh(refine(smooth, frame_side, start, {}, pupil, surround, false, nullptr, o), Vec2::Zero());
      }
    }
  }
  if (!best) {
    result.note = why;
    return result;
  }
  return finish();
}

}  // namespace hmd::tracking::detail
