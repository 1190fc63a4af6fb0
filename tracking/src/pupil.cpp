#include "hmd/tracking/pupil.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "hmd/tracking/eye_image.hpp"
#include "hmd/core/error.hpp"
#include "pupil_methods.hpp"

namespace hmd::tracking {
namespace {

float at(const cv::Mat& f, const Vec2& p) {
  const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
  if (x < 0 || y < 0 || x >= f.cols || y >= f.rows) return std::numeric_limits<float>::quiet_NaN();
  return f.at<float>(y, x);
}

/// Why a detected ellipse cannot be a pupil, or empty. `probability`: the confidence is the hybrid
/// detector's, not the share of the outline on an edge.
std::string implausible(const Ellipse& e, cv::Size size, double confidence, double min_confidence,
                        bool probability) {
  if (!(e.semi_minor >= 2.0)) return "the fitted ellipse is narrower than 2 px";
  if (e.semi_major > 0.5 * std::min(size.width, size.height))
    return "the fitted ellipse is larger than the frame";
  if (e.semi_minor < 0.2 * e.semi_major) return "the fitted ellipse is too elongated (axis ratio below 0.2)";
  if (e.center.x() < -0.5 || e.center.y() < -0.5 || e.center.x() > size.width - 0.5 ||
      e.center.y() > size.height - 0.5)
    return "the fitted ellipse's centre is outside the frame";
  if (confidence < min_confidence && probability) {
    char text[96];
    std::snprintf(text, sizeof text, "the likeliest pupil has confidence %.2f, below %.2f", confidence, min_confidence);
    return text;
  }
  if (confidence < min_confidence)
    return "the image supports only " + std::to_string(static_cast<int>(std::lround(100 * confidence))) +
           " % of the fitted ellipse";
  return {};
}

nlohmann::json ellipse_json(const Ellipse& e) {
  return {{"center_px", {e.center.x(), e.center.y()}},
          {"semi_axes_px", {e.semi_major, e.semi_minor}},
          {"angle_deg", e.angle * 180.0 / std::numbers::pi}};
}

}  // namespace

const char* to_string(EyeState state) {
  switch (state) {
    case EyeState::kClosed:
      return "closed";
    case EyeState::kVisible:
      return "visible";
    case EyeState::kPartiallyOccluded:
      return "partially_occluded";
    case EyeState::kNoPupil:
      break;
  }
  return "no_pupil";
}

const char* to_string(TrackMethod method) {
  switch (method) {
    case TrackMethod::kStarburst:
      return "starburst";
    case TrackMethod::kThreshold:
      return "threshold";
    case TrackMethod::kStengel:
      return "stengel";
    case TrackMethod::kHybrid:
      break;
  }
  return "hybrid";
}

std::optional<TrackMethod> parse_track_method(const std::string& name) {
  for (TrackMethod m : {TrackMethod::kHybrid, TrackMethod::kStengel, TrackMethod::kStarburst, TrackMethod::kThreshold})
    if (name == to_string(m)) return m;
  return std::nullopt;
}

double ellipse_support(const cv::Mat& frame, const Ellipse& e) {
  constexpr int kPoints = 64;
  int supported = 0;
  for (int k = 0; k < kPoints; ++k) {
    const Vec2 p = e.point_at(2.0 * std::numbers::pi * k / kPoints) - e.center;
    float inside = 0.0f, outside = 0.0f;
    for (double s : {0.05, 0.1, 0.15}) {
      inside += at(frame, e.center + (1.0 - s) * p);
      outside += at(frame, e.center + (1.0 + s) * p);
    }
    if (outside - inside >= 3.0f * kSupportStep) ++supported;  // false for NaN (off the frame)
  }
  return static_cast<double>(supported) / kPoints;
}

namespace {

PupilResult track(const cv::Mat& frame, const cv::Mat& lens_mask, const TrackerOptions& options,
                  const std::optional<Ellipse>& previous) {
  if (frame.type() != CV_32FC1 || frame.empty()) throw InputError("track_pupil: the frame must be CV_32FC1");
  if (lens_mask.type() != CV_8UC1 || lens_mask.size() != frame.size())
    throw InputError("track_pupil: the lens mask must be CV_8UC1 of the frame's size");
  const auto t0 = std::chrono::steady_clock::now();
  // Everything happens inside the lens mask's bounding box; positions are shifted back at the end.
  const cv::Rect box = cv::boundingRect(lens_mask);
  PupilResult r;
  if (box.area() == 0) {
    r.note = "the lens mask is empty";
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }
  const Vec2 offset(box.x, box.y);
  // 0/255 from here on, so that the stages can AND with it directly.
  const cv::Mat mask = lens_mask(box) != 0;
  const cv::Mat f = normalise_exposure(frame(box), mask);
  switch (options.method) {
    case TrackMethod::kStengel: {
      const Vec2 eye_center = options.eye_center_px ? *options.eye_center_px : lens_mask_centroid(lens_mask);
      const std::optional<CroppedShapePrior> prior =
          options.shape_prior ? std::optional<CroppedShapePrior>({*options.shape_prior, offset})
                              : std::nullopt;
      r = detail::track_stengel(f, mask, eye_center - offset, std::hypot(frame.cols, frame.rows),
                                options.stengel, prior ? &*prior : nullptr);
      break;
    }
    case TrackMethod::kStarburst:
      r = detail::track_starburst(f, mask, options.starburst, options.glints.threshold);
      break;
    case TrackMethod::kThreshold:
      r = detail::track_threshold(f, mask);
      break;
    case TrackMethod::kHybrid:
    {
      std::optional<Ellipse> last = previous;
      if (last) last->center -= offset;
      r = detail::track_hybrid(f, mask, options.hybrid, options.keep_candidates, last ? &*last : nullptr);
    }
      break;
  }
  if (r.ellipse) {
    const bool own = options.method == TrackMethod::kHybrid;
    if (!own) r.confidence = ellipse_support(f, *r.ellipse);
    r.ellipse->center += offset;
    if (const std::string why = implausible(*r.ellipse, frame.size(), r.confidence,
                                            own ? options.hybrid.min_confidence : options.min_confidence, own);
        !why.empty()) {
      r.note = why;
      r.ellipse.reset();
    }
  }
  if (!r.ellipse && r.state != EyeState::kClosed) r.state = EyeState::kNoPupil;
  if (r.approximate_px) *r.approximate_px += offset;
  for (PupilCandidate& c : r.candidates) c.ellipse.center += offset;
  // In a sequence, corneal glints are sought near the pupil only: within 4 of its semi-major axes
  // and 16 px (the cornea's reflections lie within the iris, under 3 pupil radii at the widest).
  cv::Rect area(0, 0, f.cols, f.rows);
  if (previous && r.ellipse) {
    const double reach = 4.0 * r.ellipse->semi_major + 16.0;
    const Vec2 c = r.ellipse->center - offset;
    area &= cv::Rect(static_cast<int>(c.x() - reach), static_cast<int>(c.y() - reach), static_cast<int>(2 * reach) + 1,
                     static_cast<int>(2 * reach) + 1);
  }
  r.glints = detect_glints(f(area), mask(area), options.glints);
  for (Glint& g : r.glints) g.center_px += offset + Vec2(area.x, area.y);
  r.glint_ring = glint_ring_ellipse(r.glints);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace

PupilResult track_pupil(const cv::Mat& frame, const cv::Mat& lens_mask, const TrackerOptions& options) {
  return track(frame, lens_mask, options, std::nullopt);
}

PupilSequence::PupilSequence(TrackerOptions options) : options_(std::move(options)) {
  if (options_.method != TrackMethod::kHybrid)
    throw InputError(std::string("sequence tracking is for the hybrid method, not ") + to_string(options_.method));
}

PupilResult PupilSequence::track(const cv::Mat& frame, const cv::Mat& lens_mask) {
  PupilResult r = tracking::track(frame, lens_mask, options_, last_);
  if (r.ellipse) {
    last_ = r.ellipse;
    frames_without_ = 0;
  } else if (++frames_without_ > kSequenceMemory) {
    last_.reset();
  }
  return r;
}

nlohmann::json to_json(const PupilResult& r, const std::string& image, TrackMethod method) {
  nlohmann::json glints = nlohmann::json::array();
  for (const Glint& g : r.glints)
    glints.push_back(
        {{"center_px", {g.center_px.x(), g.center_px.y()}}, {"area_px", g.area_px}, {"peak", g.peak}});
  nlohmann::json j = {{"image", image},
                      {"method", to_string(method)},
                      {"state", to_string(r.state)},
                      {"ellipse", r.ellipse ? ellipse_json(*r.ellipse) : nlohmann::json()},
                      {"confidence", r.confidence},
                      {"glints", glints},
                      {"glint_ring", r.glint_ring ? ellipse_json(*r.glint_ring) : nlohmann::json()},
                      {"time_ms", 1e3 * r.seconds}};
  if (r.approximate_px) j["approximate_px"] = {r.approximate_px->x(), r.approximate_px->y()};
  if (!r.candidates.empty()) {
    nlohmann::json candidates = nlohmann::json::array();
    for (const PupilCandidate& c : r.candidates) {
      nlohmann::json features = nlohmann::json::object();
      for (const auto& [name, value] : c.features) features[name] = value;
      candidates.push_back({{"ellipse", ellipse_json(c.ellipse)}, {"confidence", c.confidence}, {"features", features}});
    }
    j["candidates"] = candidates;
  }
  if (r.occlusion_score) j["occlusion_score"] = *r.occlusion_score;
  if (!r.note.empty()) j["note"] = r.note;
  return j;
}

}  // namespace hmd::tracking
