#include "hmd/calib/frame_perturbation.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "hmd/tracking/eye_image.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/image_io.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/random.hpp"

namespace hmd::calib {
namespace fs = std::filesystem;
namespace {

// Mask classes of docs/rendering.md.
constexpr std::uint8_t kSclera = 3, kSkin = 4;

/// The median of the frame over the pixels of one class; nullopt when there are none.
std::optional<double> class_median(const cv::Mat& frame, const cv::Mat& classes, std::uint8_t which) {
  std::vector<float> v;
  for (int y = 0; y < frame.rows; ++y)
    for (int x = 0; x < frame.cols; ++x)
      if (classes.at<std::uint8_t>(y, x) == which) v.push_back(frame.at<float>(y, x));
  if (v.empty()) return std::nullopt;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

/// Adds a Gaussian bump of `peak` and σ `sigma` at c, within 3σ.
void add_gaussian(cv::Mat& f, const Vec2& c, double sigma, double peak) {
  const int reach = static_cast<int>(std::ceil(3.0 * sigma));
  const int x0 = std::max(0, static_cast<int>(c.x()) - reach), x1 = std::min(f.cols - 1, static_cast<int>(c.x()) + reach);
  const int y0 = std::max(0, static_cast<int>(c.y()) - reach), y1 = std::min(f.rows - 1, static_cast<int>(c.y()) + reach);
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const double d2 = (x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y());
      f.at<float>(y, x) += static_cast<float>(peak * std::exp(-0.5 * d2 / (sigma * sigma)));
    }
}

}  // namespace

FramePerturbation draw_perturbation(std::uint64_t seed, std::uint64_t index, cv::Size size) {
  core::Rng rng(seed, index);
  const auto in = [&](double lo, double hi) { return lo + (hi - lo) * rng.uniform(); };
  FramePerturbation p;
  p.margin_fill = in(0.0, 0.6);
  p.sclera_gain = in(0.55, 1.0);
  p.veil = in(0.0, 0.45);
  if (rng.uniform() < 0.4) {
    p.glare = in(0.0, 0.25);
    p.glare_center_px = Vec2(in(0, size.width), in(0, size.height));
    p.glare_sigma_px = in(0.05, 0.3) * std::min(size.width, size.height);
  }
  const int specks = static_cast<int>(in(0.0, 13.0));
  for (int k = 0; k < specks; ++k)
    p.specks.push_back({Vec2(in(0, size.width), in(0, size.height)), in(1.0, 4.0),
                        (rng.uniform() < 0.5 ? -1.0 : 1.0) * in(0.05, 0.3)});
  p.blur_sigma_px = in(0.0, 1.5);
  p.gain = in(0.6, 1.4);
  p.offset = in(0.0, 0.04);
  p.gamma = in(0.8, 1.25);
  p.noise_sigma = in(0.003, 0.03);
  p.black_first_row = rng.uniform() < 0.3;
  p.noise_seed = rng.next();
  return p;
}

nlohmann::json to_json(const FramePerturbation& p) {
  nlohmann::json specks = nlohmann::json::array();
  for (const Speck& s : p.specks)
    specks.push_back({{"center_px", {s.center_px.x(), s.center_px.y()}}, {"radius_px", s.radius_px}, {"contrast", s.contrast}});
  return {{"margin_fill", p.margin_fill},
          {"sclera_gain", p.sclera_gain},
          {"veil", p.veil},
          {"glare", {{"peak", p.glare}, {"center_px", {p.glare_center_px.x(), p.glare_center_px.y()}}, {"sigma_px", p.glare_sigma_px}}},
          {"specks", specks},
          {"blur_sigma_px", p.blur_sigma_px},
          {"gain", p.gain},
          {"offset", p.offset},
          {"gamma", p.gamma},
          {"noise_sigma", p.noise_sigma},
          {"black_first_row", p.black_first_row},
          {"noise_seed", p.noise_seed}};
}

cv::Mat perturb_frame(const cv::Mat& frame, const cv::Mat& classes, const FramePerturbation& p) {
  if (frame.type() != CV_32FC1 || classes.type() != CV_8UC1 || frame.size() != classes.size())
    throw InputError("perturb_frame: the frame (CV_32FC1) and its mask (CV_8UC1) must have one size");
  cv::Mat f = frame.clone();
  double top = 0.0;
  cv::minMaxLoc(frame, nullptr, &top);
  const double skin = class_median(frame, classes, kSkin).value_or(0.75 * top);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) {
      float& v = f.at<float>(y, x);
      const std::uint8_t c = classes.at<std::uint8_t>(y, x);
      // Lid margins in the LEDs' shadow: our renders have no diffuse interreflection there.
      if (c == kSkin && v < skin / 3.0) v += static_cast<float>(p.margin_fill * skin * (1.0 - 3.0 * v / skin));
      if (c == kSclera) v *= static_cast<float>(p.sclera_gain);
      v = static_cast<float>((1.0 - p.veil) * v + p.veil * skin);
    }
  if (p.glare > 0.0) add_gaussian(f, p.glare_center_px, p.glare_sigma_px, p.glare);
  for (const Speck& s : p.specks) add_gaussian(f, s.center_px, s.radius_px, s.contrast);
  if (p.blur_sigma_px > 0.05) cv::GaussianBlur(f, f, cv::Size(), p.blur_sigma_px);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) {
      float& v = f.at<float>(y, x);
      const double level = std::pow(std::clamp(p.gain * v + p.offset, 0.0, 1.0), p.gamma);
      core::Rng rng(p.noise_seed, static_cast<std::uint64_t>(y) * static_cast<std::uint64_t>(f.cols) + x);
      const double sigma = p.noise_sigma * std::sqrt(1.0 + level);  // read noise and shot noise
      v = static_cast<float>(std::clamp(level + sigma * rng.normal(), 0.0, 1.0));
    }
  if (p.black_first_row) f.row(0).setTo(0.0);
  return f;
}

void perturb_eval_set(const std::string& source_dir, const std::string& output_dir, std::uint64_t seed,
                      const std::function<void(int, int)>& progress) {
  std::error_code ec;
  if (!fs::is_directory(source_dir, ec)) throw InputError(source_dir + ": not a directory");
  std::vector<std::string> ids;
  for (const fs::directory_entry& e : fs::directory_iterator(source_dir))
    if (e.is_directory() && fs::exists(e.path() / "labels.json")) ids.push_back(e.path().filename().string());
  std::sort(ids.begin(), ids.end());
  if (ids.empty()) throw InputError(source_dir + ": no rendered frames (<id>/labels.json) in it");
  for (const std::string& id : ids)
    for (const char* file : {"image.png", "mask.png"})
      if (!fs::is_regular_file(fs::path(source_dir) / id / file, ec))
        throw InputError((fs::path(source_dir) / id / file).string() + ": missing");
  if (core::resolved_path(source_dir) == core::resolved_path(output_dir))
    throw InputError(output_dir + ": the perturbed set must not overwrite its source");
  fs::create_directories(output_dir, ec);
  if (!fs::is_directory(output_dir, ec)) throw InputError(output_dir + ": cannot create the output directory");
  nlohmann::json doc = {{"format", "hmdsim.perturbed-set/1"},
                        {"source", fs::absolute(source_dir).lexically_normal().string()},
                        {"seed", seed},
                        {"frames", nlohmann::json::array()}};
  for (size_t i = 0; i < ids.size(); ++i) {
    const fs::path in = fs::path(source_dir) / ids[i], out = fs::path(output_dir) / ids[i];
    const cv::Mat frame = tracking::load_eye_image((in / "image.png").string());
    const core::GreyImage mask = core::read_grey_image((in / "mask.png").string());
    if (mask.width != frame.cols || mask.height != frame.rows)
      throw InputError((in / "mask.png").string() + ": not the size of its image.png");
    cv::Mat classes(frame.size(), CV_8UC1);
    for (int k = 0; k < frame.cols * frame.rows; ++k) classes.data[k] = static_cast<std::uint8_t>(mask.pixels[k]);
    const FramePerturbation p = draw_perturbation(seed, i, frame.size());
    const cv::Mat perturbed = perturb_frame(frame, classes, p);
    fs::create_directories(out, ec);
    std::vector<std::uint8_t> bytes(perturbed.total());
    for (size_t k = 0; k < bytes.size(); ++k)
      bytes[k] = static_cast<std::uint8_t>(std::lround(255.0f * perturbed.at<float>(static_cast<int>(k))));
    core::write_png8((out / "image.png").string(), frame.cols, frame.rows, bytes);
    for (const char* file : {"mask.png", "labels.json"})
      core::write_file_atomically((out / file).string(), core::read_file((in / file).string()));
    nlohmann::json entry = to_json(p);
    entry["id"] = ids[i];
    doc["frames"].push_back(entry);
    if (progress) progress(static_cast<int>(i) + 1, static_cast<int>(ids.size()));
  }
  if (fs::exists(fs::path(source_dir) / "lens_mask.png"))
    core::write_file_atomically((fs::path(output_dir) / "lens_mask.png").string(),
                               core::read_file((fs::path(source_dir) / "lens_mask.png").string()));
  core::write_file_atomically((fs::path(output_dir) / "perturbation.json").string(), doc.dump(1) + "\n");
}

}  // namespace hmd::calib
