// Image-domain perturbations of rendered eye-camera frames (docs/tracking.md, "Perturbed frames"),
// so that the trackers are tested on what real head-mounted frames show and our renders do not
// yet: a grey pupil behind veiling light, a sclera darker than the skin, lid margins that are not
// black, gain, blur, glare, dust, noise and a black first row. The rendered labels and mask stay
// exact: nothing here moves the pupil. Grey levels are of the normalised frame ([0, 1]).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "hmd/tracking/ellipse_fit.hpp"

namespace hmd::calib {

using optics::Ellipse;
using optics::Vec2;

/// A dark or bright speck of dust on the optics, as the camera sees it.
struct Speck {
  Vec2 center_px = Vec2::Zero();
  double radius_px = 1.0;
  double contrast = 0.0;  ///< added at its centre, falling off as a Gaussian of σ = radius
};

/// One frame's perturbation. The order applied: the mask classes' levels (margin_fill, sclera_gain),
/// veiling light, glare, dust, blur, gain/offset/gamma, noise, the black first row.
struct FramePerturbation {
  double margin_fill = 0.0;  ///< skin darker than a third of the skin's median is lifted by this share of that median
  double sclera_gain = 1.0;  ///< the sclera's pixels are scaled by this
  double veil = 0.0;         ///< I ← (1 − veil) I + veil · skin median: the pupil turns grey
  double glare = 0.0;        ///< a Gaussian haze of this peak …
  Vec2 glare_center_px = Vec2::Zero();
  double glare_sigma_px = 1.0;
  std::vector<Speck> specks;
  double blur_sigma_px = 0.0;
  double gain = 1.0, offset = 0.0, gamma = 1.0;  ///< I ← (gain I + offset)^gamma
  double noise_sigma = 0.0;                      ///< Gaussian read noise (plus shot noise of the same size at full scale)
  bool black_first_row = false;
  std::uint64_t noise_seed = 0;
};

/// The perturbation of frame `index` of a set drawn from `seed` (counter-based: any frame alone is
/// reproducible): margin_fill 0–0.6, sclera_gain 0.55–1, veil 0–0.45, glare 0–0.25 in 40 % of
/// frames, 0–12 specks, blur 0–1.5 px, gain 0.6–1.4, offset 0–0.04, gamma 0.8–1.25, noise
/// 0.003–0.03, a black first row in 30 % (docs/tracking.md says why these ranges).
FramePerturbation draw_perturbation(std::uint64_t seed, std::uint64_t index, cv::Size size);
nlohmann::json to_json(const FramePerturbation& p);

/// The frame (CV_32FC1, [0, 1]) perturbed, with `classes` the render's mask (CV_8UC1, docs/rendering.md
/// classes: 1 pupil, 3 sclera, 4 skin) of the same size. Throws InputError on a size or type mismatch.
cv::Mat perturb_frame(const cv::Mat& frame, const cv::Mat& classes, const FramePerturbation& p);

/// Writes a perturbed copy of a rendered evaluation set (`hmdsim eval pupil-set`'s folder):
/// DST/<id>/image.png perturbed (8 bit), mask.png and labels.json copied, lens_mask.png copied, and
/// DST/perturbation.json with the source, seed and every frame's parameters. Throws InputError
/// naming the file for a missing or unreadable frame before anything is written.
/// `progress(done, total)` after each frame.
void perturb_eval_set(const std::string& source_dir, const std::string& output_dir, std::uint64_t seed,
                      const std::function<void(int, int)>& progress = {});

}  // namespace hmd::calib
