#include "hmd/calib/pupil.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "hmd/calib/eye_image.hpp"
#include "hmd/core/error.hpp"
#include "pupil_methods.hpp"

namespace hmd::calib {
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

namespace detail {

cv::Mat remove_glints(const cv::Mat& frame, const cv::Mat& mask, double threshold, int dilate_px) {
  cv::Mat glints = (frame > threshold) & mask;
  if (cv::countNonZero(glints) == 0) return frame.clone();
  if (dilate_px > 0)
    cv::dilate(glints, glints,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * dilate_px + 1, 2 * dilate_px + 1}));
  // Normalised convolution: each glint pixel takes the mean of the other pixels in the 15 × 15 box
  // round it; the few with none there are filled from the filled ones on the next pass.
  cv::Mat out = frame.clone(), weight, sum, count;
  for (int pass = 0; pass < 8 && cv::countNonZero(glints) > 0; ++pass) {
    cv::Mat(glints == 0).convertTo(weight, CV_32F, 1.0 / 255.0);
    cv::boxFilter(out.mul(weight), sum, CV_32F, {15, 15}, {-1, -1}, false, cv::BORDER_REPLICATE);
    cv::boxFilter(weight, count, CV_32F, {15, 15}, {-1, -1}, false, cv::BORDER_REPLICATE);
    const cv::Mat fill = glints & (count > 0.5);
    cv::Mat mean = sum / cv::max(count, 1.0f);
    mean.copyTo(out, fill);
    glints &= ~fill;
  }
  return out;
}

}  // namespace detail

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

TrackerOptions gaze_chain_tracker() {
  TrackerOptions o;
  o.method = TrackMethod::kStengel;
  return o;
}

PupilSequence::PupilSequence(TrackerOptions options) : options_(std::move(options)) {
  if (options_.method != TrackMethod::kHybrid)
    throw InputError(std::string("sequence tracking is for the hybrid method, not ") + to_string(options_.method));
}

PupilResult PupilSequence::track(const cv::Mat& frame, const cv::Mat& lens_mask) {
  PupilResult r = calib::track(frame, lens_mask, options_, last_);
  if (r.ellipse) {
    last_ = r.ellipse;
    frames_without_ = 0;
  } else if (++frames_without_ > kSequenceMemory) {
    last_.reset();
  }
  return r;
}

namespace {

/// Sub-pixel drawing: coordinates in 1/16 px.
constexpr int kShift = 4;
cv::Point fixed_point(const Vec2& p) {
  return cv::Point(static_cast<int>(std::lround(p.x() * 16)), static_cast<int>(std::lround(p.y() * 16)));
}
void draw_ellipse(cv::Mat& rgb, const Ellipse& e, const cv::Scalar& colour) {
  cv::ellipse(rgb, fixed_point(e.center),
              cv::Size(static_cast<int>(std::lround(e.semi_major * 16)),
                       static_cast<int>(std::lround(e.semi_minor * 16))),
              e.angle * 180.0 / std::numbers::pi, 0.0, 360.0, colour, 1, cv::LINE_AA, kShift);
}
void draw_cross(cv::Mat& rgb, const Vec2& p, const cv::Scalar& colour, int marker, int size) {
  cv::drawMarker(rgb, cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))),
                 colour, marker, size, 1);
}
cv::Mat rgb_of(const cv::Mat& frame) {
  cv::Mat grey, rgb;
  frame.convertTo(grey, CV_8UC1, 255.0);
  cv::cvtColor(grey, rgb, cv::COLOR_GRAY2RGB);
  return rgb;
}
const cv::Scalar kRed(255, 40, 40), kGreen(40, 255, 40), kCyan(40, 220, 255), kYellow(255, 230, 0);

}  // namespace

cv::Mat draw_overlay(const cv::Mat& frame, const PupilResult& r) {
  cv::Mat rgb = rgb_of(frame);
  if (r.glint_ring) draw_ellipse(rgb, *r.glint_ring, kCyan);
  for (const Glint& g : r.glints)
    cv::circle(rgb, fixed_point(g.center_px), 3 * 16, kGreen, 1, cv::LINE_AA, kShift);
  if (r.approximate_px) draw_cross(rgb, *r.approximate_px, kYellow, cv::MARKER_TILTED_CROSS, 9);
  if (r.ellipse) {
    draw_ellipse(rgb, *r.ellipse, kRed);
    draw_cross(rgb, r.ellipse->center, kRed, cv::MARKER_CROSS, 11);
  }
  std::string text = to_string(r.state);
  if (r.ellipse) text += "  confidence " + std::to_string(r.confidence).substr(0, 4);
  cv::putText(rgb, text, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, kYellow, 1, cv::LINE_AA);
  return rgb;
}

cv::Mat draw_labels(const cv::Mat& frame, const sim::Labels& labels) {
  cv::Mat rgb = rgb_of(frame);
  for (std::size_t k = 0; k < labels.pupil_edge_px.size(); ++k)
    if (labels.pupil_edge_px[k])
      cv::circle(rgb, fixed_point(*labels.pupil_edge_px[k]), 16,
                 k < labels.pupil_edge_occluded.size() && labels.pupil_edge_occluded[k] ? kRed : kYellow, -1,
                 cv::LINE_AA, kShift);
  if (labels.pupil_ellipse) draw_ellipse(rgb, *labels.pupil_ellipse, kGreen);
  if (labels.pupil_center_px) draw_cross(rgb, *labels.pupil_center_px, kGreen, cv::MARKER_CROSS, 11);
  int glints = 0;
  for (const sim::GlintLabel& g : labels.glints)
    if (g.position_px && !g.occluded) {
      cv::circle(rgb, fixed_point(*g.position_px), 4 * 16, kCyan, 1, cv::LINE_AA, kShift);
      ++glints;
    }
  char text[96];
  std::snprintf(text, sizeof text, "labels: pupil %.2f mm, %d glints", 2.0 * labels.pupil_radius_mm, glints);
  cv::putText(rgb, text, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, kYellow, 1, cv::LINE_AA);
  return rgb;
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

}  // namespace hmd::calib
