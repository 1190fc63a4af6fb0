// The pupil trackers' stages on synthetic frames with known answers, the round trip on rendered
// frames, the evaluation arithmetic and bad input.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "hmd/tracking/glints.hpp"
#include "hmd/tracking/eye_image.hpp"
#include "hmd/tracking/pupil.hpp"
#include "hmd/tracking/pupil_shape.hpp"
#include "hmd/tracking/stengel.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/image_io.hpp"
#include "hmd/core/random.hpp"
#include "test_ellipse.hpp"
#include "test_support.hpp"

namespace hmd::tracking {
namespace {

constexpr double kPi = std::numbers::pi;

/// A synthetic eye with the rendered frames' levels: skin 0.5, an iris disc 0.25 of radius 60 px
/// round the pupil, the pupil ellipse 0.02, each pixel the mean of 8×8 sub-samples (area coverage, so
/// the edge is at its true sub-pixel place).
cv::Mat synthetic_eye(const Ellipse& pupil, cv::Size size = {320, 240}, double skin = 0.5,
                      double iris = 0.25) {
  cv::Mat f(size, CV_32FC1);
  const double c = std::cos(pupil.angle), s = std::sin(pupil.angle);
  const double iris_r = 60.0;
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      double sum = 0.0;
      for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i) {
          const Vec2 d = Vec2(x - 0.5 + (i + 0.5) / 8, y - 0.5 + (j + 0.5) / 8) - pupil.center;
          const double u = (c * d.x() + s * d.y()) / pupil.semi_major,
                       v = (-s * d.x() + c * d.y()) / pupil.semi_minor;
          sum += u * u + v * v <= 1.0 ? 0.02 : d.norm() <= iris_r ? iris : skin;
        }
      f.at<float>(y, x) = static_cast<float>(sum / 64);
    }
  return f;
}

cv::Mat everywhere(cv::Size size = {320, 240}) {
  return cv::Mat(size, CV_8UC1, cv::Scalar(255));
}

using test::ellipse;
const auto make = ellipse;

/// The paper's tracker (the stages under test below); the default method is the hybrid one.
TrackerOptions paper() {
  TrackerOptions o;
  o.method = TrackMethod::kStengel;
  return o;
}

std::vector<Vec2> on_ellipse(const Ellipse& e, int n) {
  std::vector<Vec2> p;
  for (int k = 0; k < n; ++k) p.push_back(e.point_at(2 * kPi * k / n));
  return p;
}

TEST(EllipseFit, DirectAndRansacRecoverTheEllipseAndDegenerateInputIsReported) {
  const Ellipse truth = make(100.3, 80.7, 30, 18, 25);
  std::vector<Vec2> points = on_ellipse(truth, 40);
  const EllipseFit direct = fit_ellipse_direct(points);
  ASSERT_TRUE(direct.ellipse) << direct.problem;
  EXPECT_LT((direct.ellipse->center - truth.center).norm(), 1e-9);
  EXPECT_LT(direct.rms_px, 1e-9);
  // A third of the points are outliers (an eyelid line): RANSAC ignores them, the direct fit cannot.
  for (int k = 0; k < 20; ++k) points.emplace_back(60.0 + 4.0 * k, 40.0);
  const EllipseFit robust = fit_ellipse_ransac(points);
  ASSERT_TRUE(robust.ellipse) << robust.problem;
  EXPECT_LT((robust.ellipse->center - truth.center).norm(), 1e-6);
  EXPECT_NEAR(robust.ellipse->semi_major, 30.0, 1e-6);
  EXPECT_EQ(robust.inliers, 40);
  EXPECT_GT((fit_ellipse_direct(points).ellipse->center - truth.center).norm(), 1.0);

  EXPECT_EQ(fit_ellipse_direct({Vec2(0, 0), Vec2(1, 1), Vec2(2, 2)}).problem, "fewer than 5 points (3)");
  std::vector<Vec2> line;
  for (int k = 0; k < 10; ++k) line.emplace_back(k, 2.0 * k);
  const EllipseFit collinear = fit_ellipse_direct(line);
  EXPECT_FALSE(collinear.ellipse);
  EXPECT_NE(collinear.problem.find("degenerate"), std::string::npos);
  EXPECT_FALSE(fit_ellipse_ransac(line).ellipse);
}

TEST(EllipseFit, KnownShapeFromAShortArcAndTheFitNearAShape) {
  const Ellipse truth = make(100.3, 80.7, 30, 21, 25);
  const Eigen::Matrix2d shape = shape_matrix(truth);
  // A fifth of the curve (the lower arc a lid leaves) and twice as many points scattered round it, more than
  // 3 px off.
  std::vector<Vec2> points;
  for (int k = 0; k < 20; ++k) points.push_back(truth.point_at(kPi * (0.4 + 0.4 * k / 19.0)));
  core::Rng rng(7, 1);
  while (points.size() < 60)
    if (const Vec2 p(200.0 * rng.uniform(), 160.0 * rng.uniform()); ellipse_distance(truth, p) > 3.0)
      points.push_back(p);
  const EllipseFit shaped =
      fit_shaped_ellipse_ransac(points, shape, {.min_inlier_fraction = 0.25, .max_semi_major_px = 100.0});
  ASSERT_TRUE(shaped.ellipse) << shaped.problem;
  EXPECT_LT((shaped.ellipse->center - truth.center).norm(), 1e-6);
  EXPECT_NEAR(shaped.ellipse->semi_major, 30.0, 1e-6);
  EXPECT_NEAR(shaped.ellipse->semi_minor, 21.0, 1e-6);
  EXPECT_NEAR(std::remainder(shaped.ellipse->angle - truth.angle, kPi), 0.0, 1e-9);
  EXPECT_EQ(shaped.inliers, 20);
  // A lower size bound excludes it; too few points are reported
  const EllipseFit larger = fit_shaped_ellipse_ransac(
      points, shape, {.min_inlier_fraction = 0.25, .min_semi_major_px = 31.0, .max_semi_major_px = 100.0});
  // (what passes it is a poorer candidate: fewer inliers than the truth's 20).
  if (larger.ellipse) {
    EXPECT_GE(larger.ellipse->semi_major, 31.0);
    EXPECT_LT(larger.inliers, 20);
  }
  EXPECT_EQ(fit_shaped_ellipse_ransac({Vec2(0, 0), Vec2(1, 0)}, shape).problem, "fewer than 3 points (2)");

  // Near a shape: on the short arc, a prior that is right gives the truth …
  const std::vector<Vec2> arc(points.begin(), points.begin() + 20);
  const Ellipse start = make(102.0, 83.0, 28.0, 20.0, 20.0);
  const EllipseFit held = fit_ellipse_near_shape(arc, start, shape, 0.03, 0.5);
  ASSERT_TRUE(held.ellipse) << held.problem;
  EXPECT_LT((held.ellipse->center - truth.center).norm(), 1e-4);
  // … and on the whole curve the points overrule a prior 0.1 off in axis ratio and 15° in angle
  // (about 0.2 in M's entries, over 6σ): 60 points at 0.5 px fix
  // the shape's entries to about 0.005, so the prior pulls them by (0.005 / 0.03)² of its offset.
  const Eigen::Matrix2d wrong = shape_matrix(make(0, 0, 30, 24, 40));
  const EllipseFit whole = fit_ellipse_near_shape(on_ellipse(truth, 60), start, wrong, 0.03, 0.5);
  ASSERT_TRUE(whole.ellipse) << whole.problem;
  EXPECT_LT((whole.ellipse->center - truth.center).norm(), 0.01);
  EXPECT_NEAR(whole.ellipse->semi_minor / whole.ellipse->semi_major, 0.7, 0.01);
  // On the short arc, a prior 1σ off (axis ratio 0.72 for 0.7) moves the centre by about the
  // minor axis's error, 0.02 × 21 px.
  const Eigen::Matrix2d off = shape_matrix(make(0, 0, 30, 21.6, 25));
  EXPECT_LT((fit_ellipse_near_shape(arc, start, off, 0.03, 0.5).ellipse->center - truth.center).norm(), 1.0);
}

TEST(EllipseFit, DistanceIsExactForCirclesAndCloseForEllipses) {
  const Ellipse circle = make(5, 5, 10, 10, 0);
  EXPECT_NEAR(ellipse_distance(circle, Vec2(5, 17)), 2.0, 1e-12);
  EXPECT_NEAR(ellipse_distance(circle, Vec2(5 + 6 / std::sqrt(2.0), 5 + 6 / std::sqrt(2.0))), 4.0, 1e-12);
  // Against the brute-force nearest point, for axis ratio 0.6 and points within 2 px of the curve
  // (the inlier distances used): within 10 % of the distance.
  const Ellipse e = make(0, 0, 30, 18, 30);
  const std::vector<Vec2> curve = on_ellipse(e, 20000);
  for (int k = 0; k < 36; ++k) {
    const Vec2 on = e.point_at(2 * kPi * k / 36);
    for (double off : {-2.0, -0.7, 0.5, 1.9}) {
      const Vec2 p = e.center + (on - e.center) * (1.0 + off / (on - e.center).norm());
      double best = 1e9;
      for (const Vec2& q : curve) best = std::min(best, (p - q).norm());
      EXPECT_NEAR(ellipse_distance(e, p), best, 0.1 * best + 1e-3) << k << " " << off;
    }
  }
}

TEST(Stengel, ApproximatePositionAndClosedEye) {
  const Ellipse pupil = make(170.4, 110.6, 16, 16, 0);
  const cv::Mat f = synthetic_eye(pupil);
  const std::optional<Vec2> p = approximate_pupil_position(f, everywhere(), 10.0);
  ASSERT_TRUE(p);
  // (1 − I)^10: the pupil weighs 0.82, the iris 0.056, the skin 1e-3: within 2 px of the centre.
  EXPECT_LT((*p - pupil.center).norm(), 2.0);
  EXPECT_LT(window_mean(f, *p, 70), 0.4);
  const cv::Mat lid(f.size(), CV_32FC1, cv::Scalar(0.6));
  EXPECT_GT(window_mean(lid, Vec2(160, 120), 70), 0.4);
  const PupilResult closed = track_pupil(lid, everywhere(), paper());
  EXPECT_EQ(closed.state, EyeState::kClosed);
  EXPECT_FALSE(closed.ellipse);
  EXPECT_FALSE(approximate_pupil_position(f, cv::Mat::zeros(f.size(), CV_8UC1), 10.0));
}

TEST(Stengel, HistogramValleyBelowThePupilPeak) {
  // Bright-pupil image with noise (σ 0.02): 900 pupil pixels at 0.95, 20000 iris at 0.6, 30000 skin
  // at 0.3.
  cv::Mat bp(250, 204, CV_32FC1, cv::Scalar(0.3));
  bp.rowRange(0, 100).setTo(0.6);
  bp(cv::Rect(0, 200, 30, 30)).setTo(0.95);
  cv::Mat noise(bp.size(), CV_32FC1);
  cv::RNG(3).fill(noise, cv::RNG::NORMAL, 0.0, 0.02);
  bp += noise;
  const std::optional<double> h = brightest_local_minimum(bp, everywhere(bp.size()), 64, 2);
  ASSERT_TRUE(h);
  EXPECT_GT(*h, 0.7);
  EXPECT_LT(*h, 0.93);
  const cv::Mat flat(100, 100, CV_32FC1, cv::Scalar(0.5));
  EXPECT_FALSE(brightest_local_minimum(flat, everywhere(flat.size()), 64, 2));
}

TEST(Stengel, CloseAndColinearPointRemoval) {
  // A square's outline sampled every 1 px: close-point removal keeps every 5th.
  std::vector<Vec2> square;
  for (int i = 0; i < 40; ++i) square.emplace_back(i, 0);
  for (int i = 0; i < 40; ++i) square.emplace_back(40, i);
  for (int i = 0; i < 40; ++i) square.emplace_back(40 - i, 40);
  for (int i = 0; i < 40; ++i) square.emplace_back(0, 40 - i);
  const std::vector<Vec2> sparse = remove_close_points(square, 5.0);
  EXPECT_EQ(sparse.size(), 32u);
  for (size_t i = 1; i < sparse.size(); ++i) EXPECT_GE((sparse[i] - sparse[i - 1]).norm(), 5.0);
  // Colinear removal (3 points either side): an edge point whose neighbours both lie on its edge goes;
  // the corners and the points within two places of them stay.
  const std::vector<Vec2> bends = remove_colinear_points(sparse, 3, 2.5);
  EXPECT_EQ(bends.size(), 20u);
  for (const Vec2& p : bends) {
    const double to_corner = std::min(std::abs(p.x() - 20.0), std::abs(p.y() - 20.0));
    EXPECT_GE(to_corner, 10.0) << p.transpose();
  }
  // Every point of an ellipse of axis ratio 0.4 stays.
  EXPECT_EQ(remove_colinear_points(on_ellipse(make(0, 0, 50, 20, 30), 60), 3, 2.5).size(), 60u);
}

TEST(Stengel, ColinearRemovalDropsTheLidLine) {
  // The visible cap of a pupil (radius 40) above a lower lid, a 200 px arc through the corners: the
  // contour of the dark region sampled every 5 px. The lid points go and the pupil's arc stays, so
  // the fit sees only the arc.
  const double r = 40.0, y_lid = 16.0, corner_x = std::sqrt(r * r - y_lid * y_lid);
  const double lid_r = 200.0, lid_center_y = y_lid - std::sqrt(lid_r * lid_r - corner_x * corner_x);
  // The points are rounded to whole pixels, as a traced contour's are.
  const auto pixel = [](double x, double y) { return Vec2(std::round(x), std::round(y)); };
  std::vector<Vec2> arc, lid;
  const double start = std::atan2(y_lid, corner_x);  // the right corner, going the long way round
  for (double t = start; t > start - (2.0 * std::numbers::pi - 2.0 * start); t -= 5.0 / r)
    arc.push_back(pixel(r * std::cos(t), r * std::sin(t)));
  for (double x = -corner_x; x < corner_x; x += 5.0)
    lid.push_back(pixel(x, lid_center_y + std::sqrt(lid_r * lid_r - x * x)));
  std::vector<Vec2> contour = arc;
  contour.insert(contour.end(), lid.begin(), lid.end());
  // Lid points whose neighbours 3 places away lie on the lid go, unless the pixel rounding bends
  // them (up to 1 px over 30 px: a 113 px radius, inside the limit); those nearer a corner, whose
  // circle reaches round it, may stay. RANSAC treats the few left as outliers.
  const auto kept_by = [&](int span, const Vec2& p) {
    const std::vector<Vec2> kept = remove_colinear_points(contour, span, 2.5);
    return std::find(kept.begin(), kept.end(), p) != kept.end();
  };
  for (const Vec2& p : arc) EXPECT_TRUE(kept_by(3, p)) << p.transpose();
  int middle = 0, dropped = 0;
  for (const Vec2& p : lid)
    if (std::abs(p.x()) < corner_x - 15.0) {
      ++middle;
      dropped += kept_by(3, p) ? 0 : 1;
    }
  EXPECT_GE(dropped, 0.6 * middle);
  // On neighbouring points (span 1) the rounding makes parts of the arc look straight.
  EXPECT_TRUE(std::any_of(arc.begin(), arc.end(), [&](const Vec2& p) { return !kept_by(1, p); }));
}

TEST(Stengel, VisiblePupilAtSubPixelPosition) {
  for (const Ellipse& truth :
       {make(160.3, 118.7, 16, 16, 0), make(150.55, 125.2, 28, 21, 35), make(175.8, 110.1, 9, 8, 80)}) {
    const cv::Mat f = synthetic_eye(truth);
    const PupilResult r = track_pupil(f, everywhere(), paper());
    ASSERT_EQ(r.state, EyeState::kVisible) << r.note;
    ASSERT_TRUE(r.ellipse) << r.note;
    // Hull vertices of the thresholded pixels: the centre within 0.25 px, the axes within 1 px.
    EXPECT_LT((r.ellipse->center - truth.center).norm(), 0.25) << truth.semi_major;
    EXPECT_NEAR(r.ellipse->semi_major, truth.semi_major, 1.0);
    EXPECT_NEAR(r.ellipse->semi_minor, truth.semi_minor, 1.0);
    EXPECT_GT(r.confidence, 0.95);
    ASSERT_TRUE(r.occlusion_score);
    EXPECT_LT(*r.occlusion_score, 0.3);
  }
}

/// The synthetic eye with an upper lid (skin) down to `lid_y` and dark lashes hanging from it.
cv::Mat lidded(const Ellipse& truth, int lid_y, bool lashes, double lid = 0.62) {
  cv::Mat f = synthetic_eye(truth);
  f.rowRange(0, lid_y).setTo(lid);
  if (lashes)
    for (int x = 100; x < 230; x += 6) cv::line(f, {x, lid_y - 25}, {x + 4, lid_y + 12}, cv::Scalar(0.05), 1);
  return f;
}

TEST(Stengel, OcclusionScoreRisesWithLidAndLashes) {
  const Ellipse truth = make(160.2, 120.4, 20, 20, 0);
  const Occlusion clean =
      pupil_occlusion(synthetic_eye(truth), everywhere(), truth.center, StengelConstants{});
  const Occlusion lid =
      pupil_occlusion(lidded(truth, 110, false), everywhere(), truth.center, StengelConstants{});
  const Occlusion lashes =
      pupil_occlusion(lidded(truth, 110, true), everywhere(), truth.center, StengelConstants{});
  EXPECT_LT(clean.theta, 0.3);
  EXPECT_GT(lid.m2, clean.m2 + 0.1);
  EXPECT_GT(lashes.m1, lid.m1);
  EXPECT_GT(lashes.theta, clean.theta);
}

TEST(Stengel, AnEyelidLineThroughThePupil) {
  // The lid hides the top 30 % of the pupil; the fit must follow the visible arc, not the lid line.
  const Ellipse truth = make(160.4, 120.3, 22, 20, 10);
  for (bool lashes : {false, true}) {
    const PupilResult r = track_pupil(lidded(truth, 108, lashes), everywhere(), paper());
    ASSERT_TRUE(r.ellipse) << r.note;
    EXPECT_LT((r.ellipse->center - truth.center).norm(), 1.0) << lashes;
    EXPECT_GT(r.confidence, 0.5);
    EXPECT_LT(r.confidence, 0.95);  // the hidden part of the contour has no edge
  }
  // Alg. 5 on its own, on the same frame.
  std::string note;
  const std::optional<Ellipse> occluded = detect_occluded_pupil(
      lidded(truth, 108, true), everywhere(), truth.center, Vec2(160, 120), 400.0, StengelConstants{}, note);
  ASSERT_TRUE(occluded) << note;
  EXPECT_LT((occluded->center - truth.center).norm(), 2.0);
}

TEST(Glints, RemovalFillsFromTheSurroundings) {
  // Saturated glints on a level background and on a ramp: the fill is the background's level (the
  // mean of a constant), and on the ramp the mean of a box centred on a pixel of a linear field is
  // its value, up to the asymmetry the glint's own pixels cause (< 0.01 over a 0.002 / px ramp).
  cv::Mat flat(80, 80, CV_32FC1, cv::Scalar(0.3)), ramp(80, 80, CV_32FC1);
  for (int y = 0; y < 80; ++y)
    for (int x = 0; x < 80; ++x) ramp.at<float>(y, x) = 0.2f + 0.002f * static_cast<float>(x);
  for (cv::Mat* f : {&flat, &ramp}) {
    const cv::Mat before = f->clone();
    cv::circle(*f, {40, 40}, 3, cv::Scalar(1.0), cv::FILLED);
    cv::circle(*f, {20, 60}, 2, cv::Scalar(1.0), cv::FILLED);
    const cv::Mat out = remove_glints(*f, everywhere({80, 80}), 0.9, 2);
    double worst = 0.0;
    cv::minMaxLoc(cv::abs(out - before), nullptr, &worst);
    EXPECT_LT(worst, f == &flat ? 1e-6 : 0.01);
  }
  // A bright region wider than one box is filled from its rim inwards, pass by pass.
  cv::Mat wide(120, 120, CV_32FC1, cv::Scalar(0.3));
  cv::circle(wide, {60, 60}, 25, cv::Scalar(1.0), cv::FILLED);
  double top = 0.0;
  cv::minMaxLoc(remove_glints(wide, everywhere({120, 120}), 0.9, 2), nullptr, &top);
  EXPECT_NEAR(top, 0.3, 1e-6);
}

TEST(Glints, SubPixelCentroidsAndTheRing) {
  cv::Mat f(240, 320, CV_32FC1, cv::Scalar(0.3));
  const Ellipse ring = make(160.2, 119.7, 40, 34, 15);
  std::vector<Vec2> truth;
  for (int k = 0; k < 12; ++k) {
    const Vec2 c = ring.point_at(2 * kPi * k / 12);
    truth.push_back(c);
    for (int y = -4; y <= 4; ++y)
      for (int x = -4; x <= 4; ++x) {
        const Vec2 p(std::floor(c.x()) + x, std::floor(c.y()) + y);
        const double v = 0.3 + 0.7 * std::exp(-(p - c).squaredNorm() / (2 * 1.2 * 1.2));
        f.at<float>(static_cast<int>(p.y()), static_cast<int>(p.x())) = static_cast<float>(v);
      }
  }
  f(cv::Rect(10, 10, 3, 3)).setTo(1.0);  // a speck off the ring
  const std::vector<Glint> glints = detect_glints(f, everywhere());
  ASSERT_EQ(glints.size(), 13u);
  for (const Vec2& t : truth) {
    double best = 1e9;
    for (const Glint& g : glints) best = std::min(best, (g.center_px - t).norm());
    // Above-threshold weighting of a symmetric spot: the centroid within 0.1 px.
    EXPECT_LT(best, 0.1);
  }
  const std::optional<Ellipse> fitted = glint_ring_ellipse(glints);
  ASSERT_TRUE(fitted);
  EXPECT_LT((fitted->center - ring.center).norm(), 0.1);
  EXPECT_NEAR(fitted->semi_major, 40.0, 0.1);
  EXPECT_FALSE(glint_ring_ellipse({glints.begin(), glints.begin() + 4}));
}

TEST(Tracker, AFrameWithNoPupilIsNoPupilForEveryMethod) {
  // Grey texture with no dark blob: no method may make up an ellipse.
  cv::Mat f(240, 320, CV_32FC1);
  cv::RNG rng(7);
  rng.fill(f, cv::RNG::UNIFORM, 0.3, 0.38);
  for (TrackMethod m : {TrackMethod::kHybrid, TrackMethod::kStengel, TrackMethod::kStarburst, TrackMethod::kThreshold}) {
    TrackerOptions o;
    o.method = m;
    const PupilResult r = track_pupil(f, everywhere(), o);
    EXPECT_FALSE(r.ellipse) << to_string(m);
    EXPECT_LT(r.confidence, 0.25) << to_string(m);
    if (m == TrackMethod::kStengel) {
      EXPECT_EQ(r.state, EyeState::kClosed);  // Alg. 1: bright round p̃ (0.75 after normalisation)
    } else {
      EXPECT_EQ(r.state, EyeState::kNoPupil) << to_string(m);
      EXPECT_FALSE(r.note.empty()) << to_string(m);
    }
  }
}

TEST(Tracker, BaselinesFindAClearPupil) {
  const Ellipse truth = make(160.3, 118.7, 18, 16, 20);
  for (TrackMethod m : {TrackMethod::kStarburst, TrackMethod::kThreshold}) {
    TrackerOptions o;
    o.method = m;
    const PupilResult r = track_pupil(synthetic_eye(truth), everywhere(), o);
    ASSERT_TRUE(r.ellipse) << to_string(m) << ": " << r.note;
    EXPECT_LT((r.ellipse->center - truth.center).norm(), 0.5) << to_string(m);
  }
}

TEST(Tracker, SizesAndTypesAreChecked) {
  const cv::Mat f(240, 320, CV_32FC1, cv::Scalar(0.5));
  EXPECT_THROW(track_pupil(f, everywhere({100, 100})), InputError);
  EXPECT_THROW(track_pupil(cv::Mat(240, 320, CV_8UC1), everywhere()), InputError);
}

TEST(Tracker, LensMaskCentroidAndTheDefaultEyeCentre) {
  cv::Mat mask = cv::Mat::zeros(240, 320, CV_8UC1);
  mask(cv::Rect(100, 50, 41, 21)).setTo(255);  // x 100…140, y 50…70
  const Vec2 c = lens_mask_centroid(mask);
  EXPECT_NEAR(c.x(), 120.0, 1e-9);
  EXPECT_NEAR(c.y(), 60.0, 1e-9);
  EXPECT_THROW(lens_mask_centroid(cv::Mat::zeros(240, 320, CV_8UC1)), InputError);
  // track_pupil without eye_center_px uses the centroid: the same result as passing it.
  const cv::Mat f = synthetic_eye(make(160.3, 118.7, 16, 16, 0));
  TrackerOptions given = paper();
  given.eye_center_px = lens_mask_centroid(everywhere());
  const PupilResult a = track_pupil(f, everywhere(), paper()), b = track_pupil(f, everywhere(), given);
  ASSERT_TRUE(a.ellipse && b.ellipse);
  EXPECT_EQ(a.ellipse->center, b.ellipse->center);
}

using test::error_of;

TEST(EyeImage, BadFilesGiveOneLineErrors) {
  const std::string dir = test::private_temp_dir();
  EXPECT_NE(error_of([&] { load_eye_image(dir + "missing.png"); }).find("missing.png: cannot read the image"),
            std::string::npos);
  const std::string junk = test::write_temp("junk.png", "not a png at all");
  EXPECT_NE(error_of([&] { load_eye_image(junk); }).find("junk.png: cannot read the image"),
            std::string::npos);
  const std::string empty = test::write_temp("empty.png", "");
  EXPECT_NE(error_of([&] { load_eye_image(empty); }).find("empty.png"), std::string::npos);
  // Colour becomes its luma (hybrid_test checks that an RGB file tracks as its grey one).
  const std::string rgb = dir + "rgb.png";
  core::write_png_rgb8(rgb, 4, 3, std::vector<std::uint8_t>(36, 51));
  EXPECT_NEAR(load_eye_image(rgb).at<float>(1, 1), 0.2f, 1e-6);
  const std::string grey = dir + "grey16.png";
  core::write_png16(grey, 4, 3, std::vector<std::uint16_t>(12, 65535));
  const cv::Mat g = load_eye_image(grey);
  EXPECT_EQ(g.cols, 4);
  EXPECT_FLOAT_EQ(g.at<float>(2, 3), 1.0f);
  const std::string mask = dir + "mask.png";
  core::write_png8(mask, 4, 3, std::vector<std::uint8_t>(12, 0));
  EXPECT_NE(error_of([&] { load_lens_mask(mask, {4, 3}); }).find("no lens pixel"), std::string::npos);
  EXPECT_NE(error_of([&] {
              load_lens_mask(mask, {640, 480});
            }).find("mask.png: the lens mask is 4x3 px but the frames are 640x480"),
            std::string::npos);
}

TEST(PupilShape, ShapeOfAnEllipseAndThePriorOnExactSamples) {
  const Ellipse e = make(100.0, 80.0, 40.0, 30.0, 25.0);
  const PupilShape s = shape_of(e, 2.0);
  EXPECT_NEAR(s.metric.determinant(), 1.0, 1e-12);
  EXPECT_NEAR(s.px_per_mm, std::sqrt(40.0 * 30.0) / 2.0, 1e-12);
  // Every point of the ellipse has (p − c)ᵀ M (p − c) = a b.
  for (const Vec2& p : on_ellipse(e, 12))
    EXPECT_NEAR((p - e.center).dot(s.metric * (p - e.center)), 1200.0, 1e-9);
  const auto [ratio, angle] = test::ratio_and_angle(s.metric);
  EXPECT_NEAR(ratio, 0.75, 1e-12);
  EXPECT_NEAR(std::remainder(angle - 25.0 * kPi / 180.0, kPi), 0.0, 1e-12);
  // Samples whose shape varies smoothly (axis and angle linear in the position, so M's entries
  // nearly quadratic) are reproduced by a degree-2 prior to 2e-3.
  std::vector<PupilShapeSample> samples;
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 7; ++j) {
      const double x = 40.0 * i, y = 30.0 * j;
      samples.push_back(
          {Vec2(x, y), 2.0, shape_of(make(x, y, 40.0 + 1e-4 * x * y, 30.0, 1e-3 * (x - y)), 2.0)});
    }
  const PupilShapePrior quadratic(samples, 2);
  EXPECT_LT(
      (quadratic.at(Vec2(120.0, 90.0), 2.0).metric - shape_of(make(0, 0, 41.08, 30.0, 0.03), 2.0).metric)
          .norm(),
      2e-3);
  EXPECT_NE(test::error_of([&] {
              PupilShapePrior(std::vector<PupilShapeSample>(samples.begin(), samples.begin() + 5), 2);
            }).find("5 traced pupils for 18 polynomial terms"),
            std::string::npos);
}

/// A prior of one shape everywhere (that of `e`), as if traced at pupils of radius 2 mm.
std::shared_ptr<const PupilShapePrior> constant_prior(const Ellipse& e) {
  std::vector<PupilShapeSample> samples;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) samples.push_back({Vec2(40.0 * i, 30.0 * j), 2.0, shape_of(e, 2.0)});
  return std::make_shared<const PupilShapePrior>(samples, 1);
}

TEST(Stengel, APupilCapUnderALidWithTheShapePrior) {
  // The lid (in shadow, so that the eye is open by Alg. 1) hides the top 70 % of the pupil; its
  // lower arc is all the tracker has.
  const Ellipse truth = make(160.4, 110.3, 30, 22, 8);
  const cv::Mat frame = lidded(truth, 118, false, 0.35);
  const PupilResult without = track_pupil(frame, everywhere(), paper());
  TrackerOptions with = paper();
  with.shape_prior = constant_prior(truth);
  const PupilResult r = track_pupil(frame, everywhere(), with);
  ASSERT_TRUE(r.ellipse) << r.note;
  // The threshold puts the segmented edge within half a pixel of the true one, and the centre of
  // an arc of a third of the curve moves by up to twice that: within 1 px.
  EXPECT_LT((r.ellipse->center - truth.center).norm(), 1.0);
  EXPECT_NEAR(r.ellipse->semi_minor / r.ellipse->semi_major, 22.0 / 30.0, 0.02);
  ASSERT_TRUE(without.ellipse) << without.note;
  EXPECT_GT((without.ellipse->center - truth.center).norm(), 2.0);
  // A whole pupil is fitted freely, even against a prior of another shape.
  TrackerOptions other = paper();
  other.shape_prior = constant_prior(make(0, 0, 30, 15, 60));
  const Ellipse round = make(150.55, 125.2, 28, 21, 35);
  const PupilResult whole = track_pupil(synthetic_eye(round), everywhere(), other);
  ASSERT_TRUE(whole.ellipse) << whole.note;
  EXPECT_LT((whole.ellipse->center - round.center).norm(), 0.25);
}

}  // namespace
}  // namespace hmd::tracking
