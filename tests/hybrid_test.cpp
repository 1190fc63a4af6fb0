// The hybrid pupil detector on synthetic eyes with known answers (sub-pixel centres, a grey pupil,
// a lid, glints on the outline, no pupil, a black first row, colour and 16-bit files, sequences),
// the evaluation against a ground-truth table, and the frame perturbations.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "hmd/calib/eye_image.hpp"
#include "hmd/calib/frame_perturbation.hpp"
#include "hmd/calib/pupil.hpp"
#include "hmd/calib/pupil_eval.hpp"
#include "hmd/sim/image_io.hpp"
#include "hmd/core/output.hpp"
#include "test_ellipse.hpp"
#include "test_support.hpp"

namespace hmd::calib {
namespace {

using test::ellipse;

/// The grey levels of a synthetic eye: pupil, iris (a disc 2.6 pupil radii wide), skin.
struct Levels {
  double pupil = 0.05, iris = 0.3, skin = 0.6;
};

/// A synthetic eye of 384×288 px: each pixel the area mean (6×6 sub-samples) of the pupil ellipse,
/// the iris disc and the skin, so that every edge lies at its true sub-pixel place; a lid of skin
/// level above `lid_y`; Gaussian noise of `noise` (seeded).
cv::Mat eye(const Ellipse& pupil, const Levels& l = {}, double lid_y = -1e9, double noise = 0.005,
            int seed = 1) {
  cv::Mat f(288, 384, CV_32FC1);
  const double c = std::cos(pupil.angle), s = std::sin(pupil.angle);
  const double iris = 2.6 * std::sqrt(pupil.semi_major * pupil.semi_minor);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) {
      double sum = 0.0;
      for (int j = 0; j < 6; ++j)
        for (int i = 0; i < 6; ++i) {
          const Vec2 p(x - 0.5 + (i + 0.5) / 6, y - 0.5 + (j + 0.5) / 6);
          const Vec2 d = p - pupil.center;
          const double u = (c * d.x() + s * d.y()) / pupil.semi_major, v = (-s * d.x() + c * d.y()) / pupil.semi_minor;
          sum += p.y() < lid_y ? l.skin : u * u + v * v <= 1.0 ? l.pupil : d.norm() <= iris ? l.iris : l.skin;
        }
      f.at<float>(y, x) = static_cast<float>(sum / 36);
    }
  cv::Mat n(f.size(), CV_32FC1);
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  rng.fill(n, cv::RNG::NORMAL, 0.0, noise);
  return cv::min(cv::max(f + n, 0.0), 1.0);
}

cv::Mat whole(cv::Size size = {384, 288}) { return cv::Mat(size, CV_8UC1, cv::Scalar(255)); }

TEST(Hybrid, SubPixelCentresOfBlackAndGreyPupils) {
  // Levels of the paper's renders (a black pupil) and of a VR headset's frames (the pupil at about
  // 45 % of the skin, the iris between).
  for (const Levels& l : {Levels{}, Levels{0.3, 0.48, 0.66}})
    for (const Ellipse& truth : {ellipse(190.3, 140.7, 22, 22, 0), ellipse(170.55, 120.2, 30, 20, 35),
                                 ellipse(220.8, 150.1, 9, 8, 80)}) {
      const PupilResult r = track_pupil(eye(truth, l), whole());
      ASSERT_TRUE(r.ellipse) << r.note;
      // Edges from the steepest rise on rays (0.5 px samples, a parabola at the peak): the measured
      // error is below 0.04 px here; 0.1 px leaves room for the noise.
      EXPECT_LT((r.ellipse->center - truth.center).norm(), 0.1) << truth.semi_major << " " << l.pupil;
      EXPECT_NEAR(r.ellipse->semi_major, truth.semi_major, 0.3);
      EXPECT_NEAR(r.ellipse->semi_minor, truth.semi_minor, 0.3);
      EXPECT_EQ(r.state, EyeState::kVisible);
      EXPECT_GT(r.confidence, 0.9);
    }
}

TEST(Hybrid, GlintsOnTheOutlineAndABlackFirstRow) {
  const Ellipse truth = ellipse(200.4, 130.6, 20, 18, 10);
  cv::Mat f = eye(truth);
  // Four saturated glints, two of them on the pupil's outline.
  for (const Vec2& g : {truth.point_at(0.3), truth.point_at(2.5), Vec2(190, 122), Vec2(205, 140)})
    cv::circle(f, cv::Point(static_cast<int>(g.x()), static_cast<int>(g.y())), 2, cv::Scalar(1.0), cv::FILLED);
  const PupilResult clean = track_pupil(f, whole());
  ASSERT_TRUE(clean.ellipse) << clean.note;
  EXPECT_LT((clean.ellipse->center - truth.center).norm(), 0.2);
  EXPECT_GE(clean.glints.size(), 4u);
  // A video grabber's black first row changes nothing.
  f.row(0).setTo(0.0);
  const PupilResult row = track_pupil(f, whole());
  ASSERT_TRUE(row.ellipse) << row.note;
  EXPECT_LT((row.ellipse->center - clean.ellipse->center).norm(), 1e-9);
}

TEST(Hybrid, APupilUnderALid) {
  // The upper lid (skin) hides the top 35 % of the pupil's height; the lower arc decides.
  const Ellipse truth = ellipse(190.3, 140.2, 24, 21, 5);
  const PupilResult r = track_pupil(eye(truth, {}, 140.2 - 0.3 * 21), whole());
  ASSERT_TRUE(r.ellipse) << r.note;
  // The lid's line falls out of the fit; the arc of 60 % of the outline gives the centre within
  // 1 px (the measured error is 0.05 px), and the covered top makes the state partly occluded.
  EXPECT_LT((r.ellipse->center - truth.center).norm(), 1.0);
  EXPECT_EQ(r.state, EyeState::kPartiallyOccluded);
  // Closed: the lid over the whole pupil leaves no pupil to report.
  const PupilResult closed = track_pupil(eye(truth, {}, 200.0), whole());
  EXPECT_FALSE(closed.ellipse);
  EXPECT_FALSE(closed.note.empty());
}

TEST(Hybrid, NoPupilGivesNoEllipse) {
  // Skin with a dark line of lashes across it, as a closed eye shows.
  cv::Mat f = eye(ellipse(-500, -500, 10, 10, 0));
  for (int x = 60; x < 330; x += 3)
    cv::line(f, cv::Point(x, 150), cv::Point(x + 4, 175 + (x % 7)), cv::Scalar(0.08), 2);
  const PupilResult r = track_pupil(f, whole());
  EXPECT_FALSE(r.ellipse);
  EXPECT_EQ(r.state, EyeState::kNoPupil);
  EXPECT_LT(r.confidence, 0.5);
}

TEST(Hybrid, ColourAnd16BitFilesGiveTheGreyFramesResult) {
  const Ellipse truth = ellipse(180.2, 150.9, 18, 15, 30);
  const cv::Mat f = eye(truth);
  std::vector<std::uint8_t> grey(f.total()), rgb(3 * f.total());
  std::vector<std::uint16_t> deep(f.total());
  for (size_t i = 0; i < f.total(); ++i) {
    const float v = f.at<float>(static_cast<int>(i));
    grey[i] = static_cast<std::uint8_t>(std::lround(255 * v));
    rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = grey[i];
    deep[i] = static_cast<std::uint16_t>(std::lround(65535 * v));
  }
  const std::string dir = test::private_temp_dir();
  sim::write_png8(dir + "grey.png", f.cols, f.rows, grey);
  sim::write_png_rgb8(dir + "rgb.png", f.cols, f.rows, rgb);
  sim::write_png16(dir + "deep.png", f.cols, f.rows, deep);
  const cv::Mat a = load_eye_image(dir + "grey.png"), b = load_eye_image(dir + "rgb.png");
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);  // an IR camera's RGB file: three equal channels
  const PupilResult ra = track_pupil(a, whole()), rd = track_pupil(load_eye_image(dir + "deep.png"), whole());
  ASSERT_TRUE(ra.ellipse && rd.ellipse);
  EXPECT_LT((ra.ellipse->center - truth.center).norm(), 0.1);
  EXPECT_LT((rd.ellipse->center - truth.center).norm(), 0.1);
}

TEST(Hybrid, ASequenceFollowsThePupilThroughABlink) {
  PupilSequence sequence{TrackerOptions{}};
  std::vector<Ellipse> truth;
  for (int k = 0; k < 8; ++k) truth.push_back(ellipse(170.0 + 1.7 * k, 140.0 - 0.9 * k, 20, 18, 15));
  int frame = 0;
  for (const Ellipse& t : truth) {
    const PupilResult r = sequence.track(eye(t, {}, -1e9, 0.005, ++frame), whole());
    ASSERT_TRUE(r.ellipse) << frame << ": " << r.note;
    EXPECT_LT((r.ellipse->center - t.center).norm(), 0.1) << frame;
  }
  // A blink (three closed frames), then the pupil 12 px away from where it was: found again.
  for (int k = 0; k < 3; ++k) EXPECT_FALSE(sequence.track(eye(truth.back(), {}, 300.0, 0.005, ++frame), whole()).ellipse);
  const Ellipse after = ellipse(truth.back().center.x() + 12.0, truth.back().center.y(), 20, 18, 15);
  const PupilResult r = sequence.track(eye(after, {}, -1e9, 0.005, ++frame), whole());
  ASSERT_TRUE(r.ellipse) << r.note;
  EXPECT_LT((r.ellipse->center - after.center).norm(), 0.1);
  // The paper's method keeps no state: a sequence of it is refused.
  TrackerOptions paper;
  paper.method = TrackMethod::kStengel;
  EXPECT_THROW(PupilSequence{paper}, InputError);
}

TEST(Hybrid, CandidatesCarryTheirFeaturesAndConfidences) {
  TrackerOptions o;
  o.keep_candidates = true;
  const PupilResult r = track_pupil(eye(ellipse(190.3, 140.7, 22, 22, 0)), whole(), o);
  ASSERT_TRUE(r.ellipse);
  ASSERT_FALSE(r.candidates.empty());
  double best = 0.0;
  for (const PupilCandidate& c : r.candidates) {
    EXPECT_EQ(c.features.size(), 9u);
    best = std::max(best, c.confidence);
  }
  EXPECT_EQ(best, r.confidence);  // the reported pupil is the likeliest candidate
}

// The evaluation against a ground-truth table.

std::string result(const std::string& image, const std::optional<Vec2>& c, double confidence) {
  const nlohmann::json e =
      c ? nlohmann::json{{"center_px", {c->x(), c->y()}}, {"semi_axes_px", {10.5, 9.0}}, {"angle_deg", 0.0}}
        : nlohmann::json();
  return nlohmann::json{{"image", image},      {"method", "hybrid"}, {"state", c ? "visible" : "no_pupil"},
                        {"ellipse", e},        {"confidence", confidence}, {"time_ms", 1.0}}
             .dump() +
         "\n";
}

TEST(PupilEval, TableMetricsAgainstHandComputedValues) {
  const std::filesystem::path dir = test::private_temp_dir() + "table";
  std::filesystem::create_directories(dir);
  core::write_file_atomically((dir / "gt.csv").string(),
                             "image_path,cx,cy,major,minor,angle_deg,state\n"
                             "a.png,100,100,20,18,0,visible\n"
                             "b.png,50,60,,,,visible\n"
                             "c.png,70,80,24,20,10,partially_occluded\n"
                             "d.png,,,,,,closed\n"
                             "e.png,10,10,20,18,0,visible\n");
  const std::string d = dir.string() + "/";
  core::write_file_atomically(d + "r.jsonl", result(d + "a.png", Vec2(103, 104), 0.9) +      // 5 px off
                                                result(d + "b.png", Vec2(50.6, 60.8), 0.9) +  // 1 px
                                                result(d + "c.png", Vec2(70, 92), 0.3) +      // 12 px
                                                result(d + "d.png", std::nullopt, 0.1));
  const PupilEvaluation e = evaluate_pupil_results_against_table(d + "r.jsonl", d + "gt.csv");
  EXPECT_EQ(e.truth, "table");
  EXPECT_EQ(e.visible.frames, 2);
  EXPECT_DOUBLE_EQ(e.visible.mean_position_px, 3.0);     // (5 + 1) / 2
  EXPECT_DOUBLE_EQ(e.visible.detected_5px, 1.0);         // 5 px counts as within
  EXPECT_DOUBLE_EQ(e.visible.detected_2px, 0.5);
  EXPECT_DOUBLE_EQ(e.visible.mean_position_5px, 3.0);
  EXPECT_NEAR(e.visible.mean_offset_px.x(), 1.8, 1e-12);  // (3 + 0.6) / 2
  EXPECT_NEAR(e.visible.mean_offset_px.y(), 2.4, 1e-12);  // (4 + 0.8) / 2
  EXPECT_EQ(e.visible.sized, 1);                           // b has a centre only
  EXPECT_DOUBLE_EQ(e.visible.mean_size_px, 0.5 + 0.0);     // |10.5 − 10| + |9 − 9|
  EXPECT_EQ(e.occluded.frames, 1);
  EXPECT_DOUBLE_EQ(e.occluded.detected_10px, 0.0);
  EXPECT_EQ(e.open.frames, 3);
  EXPECT_EQ(e.closed_frames, 1);
  EXPECT_EQ(e.closed_detected, 1);
  EXPECT_EQ(e.untracked, 1);  // e.png has no result
  // Reliability: two ellipses at 0.9, both right; one at 0.3, wrong.
  EXPECT_EQ(e.reliability[4].ellipses, 2);
  EXPECT_DOUBLE_EQ(e.reliability[4].within_5px, 1.0);
  EXPECT_EQ(e.reliability[1].ellipses, 1);
  EXPECT_NEAR(e.calibration_error, (2 * 0.1 + 1 * 0.3) / 3, 1e-12);
}

TEST(PupilEval, TableErrorsNameTheFileAndTheLine) {
  const std::string d = test::private_temp_dir() + "badtable/";
  std::filesystem::create_directories(d);
  core::write_file_atomically(d + "r.jsonl", result(d + "a.png", Vec2(1, 1), 0.9));
  const auto error = [&](const std::string& table) {
    core::write_file_atomically(d + "gt.csv", table);
    return test::error_of([&] { evaluate_pupil_results_against_table(d + "r.jsonl", d + "gt.csv"); });
  };
  const std::string header = "image_path,cx,cy,major,minor,angle_deg\n";
  EXPECT_NE(error("x,y\n").find("gt.csv:1: expected the header"), std::string::npos);
  EXPECT_NE(error(header + "a.png,1,2\n").find("gt.csv:2: expected 6 columns, found 3"), std::string::npos);
  EXPECT_NE(error(header + "a.png,1,nan,3,2,0\n").find("gt.csv:2: column cy: expected a finite number"),
            std::string::npos);
  EXPECT_NE(error(header + "a.png,1,2,3,4,0\n").find("major ≥ minor"), std::string::npos);
  EXPECT_NE(error(header + "a.png,1,2,4,3,0\na.png,1,2,4,3,0\n").find("gt.csv:3: image a.png is listed twice"),
            std::string::npos);
  EXPECT_NE(error(header + "b.png,1,2,4,3,0\n").find("r.jsonl:1: the image " + d + "a.png is not in"),
            std::string::npos);
  EXPECT_NE(error("image_path,cx,cy,major,minor,angle_deg,state\na.png,1,2,4,3,0,closed\n")
                .find("\"closed\" goes with an empty cx"),
            std::string::npos);
  EXPECT_NE(error(header).find("no rows below the header"), std::string::npos);
}

// The frame perturbations.

TEST(Perturbation, ReproducibleAndTheMaskClassesLevelsMove) {
  const FramePerturbation p = draw_perturbation(3, 17, {384, 288}), q = draw_perturbation(3, 17, {384, 288});
  EXPECT_EQ(to_json(p), to_json(q));
  EXPECT_NE(to_json(p), to_json(draw_perturbation(3, 18, {384, 288})));
  // A frame of three classes: pupil (1) 0.02, sclera (3) 0.7, skin (4) 0.5 with a black margin row.
  cv::Mat f(40, 60, CV_32FC1, cv::Scalar(0.5)), classes(40, 60, CV_8UC1, cv::Scalar(4));
  f(cv::Rect(10, 10, 10, 10)).setTo(0.02);
  classes(cv::Rect(10, 10, 10, 10)).setTo(1);
  f(cv::Rect(40, 10, 10, 10)).setTo(0.7);
  classes(cv::Rect(40, 10, 10, 10)).setTo(3);
  f.row(30).setTo(0.0);
  FramePerturbation only;
  only.veil = 0.4;
  only.sclera_gain = 0.5;
  only.margin_fill = 0.6;
  const cv::Mat out = perturb_frame(f, classes, only);
  EXPECT_NEAR(out.at<float>(15, 15), 0.6 * 0.02 + 0.4 * 0.5, 1e-6);    // the pupil turns grey
  EXPECT_NEAR(out.at<float>(15, 45), 0.6 * 0.35 + 0.4 * 0.5, 1e-6);    // the sclera below the skin
  EXPECT_NEAR(out.at<float>(30, 5), 0.6 * (0.6 * 0.5) + 0.4 * 0.5, 1e-6);  // the margin lifted
  EXPECT_EQ(cv::norm(perturb_frame(f, classes, p), perturb_frame(f, classes, p), cv::NORM_INF), 0.0);
  FramePerturbation row;
  row.black_first_row = true;
  EXPECT_EQ(cv::countNonZero(perturb_frame(f, classes, row).row(0)), 0);
  EXPECT_THROW(perturb_frame(f, classes(cv::Rect(0, 0, 10, 10)), p), InputError);
}

TEST(Perturbation, ASetKeepsItsLabelsAndRefusesToOverwriteItself) {
  const std::string src = test::private_temp_dir() + "set/", dst = test::private_temp_dir() + "set_p/";
  std::filesystem::create_directories(src + "frame_0000");
  sim::write_png8(src + "frame_0000/image.png", 8, 6, std::vector<std::uint8_t>(48, 100));
  sim::write_png8(src + "frame_0000/mask.png", 8, 6, std::vector<std::uint8_t>(48, 4));
  core::write_file_atomically(src + "frame_0000/labels.json", "{\"pupil\": {}}\n");
  perturb_eval_set(src, dst, 5);
  EXPECT_EQ(core::read_file(dst + "frame_0000/labels.json"), core::read_file(src + "frame_0000/labels.json"));
  EXPECT_EQ(core::read_file(dst + "frame_0000/mask.png"), core::read_file(src + "frame_0000/mask.png"));
  const std::string first = core::read_file(dst + "frame_0000/image.png");
  perturb_eval_set(src, dst, 5);
  EXPECT_EQ(core::read_file(dst + "frame_0000/image.png"), first);  // the same seed, the same bytes
  EXPECT_NE(nlohmann::json::parse(core::read_file(dst + "perturbation.json"))["frames"][0]["gain"], nullptr);
  EXPECT_NE(test::error_of([&] { perturb_eval_set(src, src, 5); }).find("must not overwrite its source"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { perturb_eval_set(dst + "frame_0000", dst + "x", 5); }).find("no rendered frames"),
            std::string::npos);
}

}  // namespace
}  // namespace hmd::calib
