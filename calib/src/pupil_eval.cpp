#include "hmd/calib/pupil_eval.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "hmd/optics/error.hpp"
#include "hmd/sim/image_io.hpp"
#include "hmd/sim/lens_mask.hpp"
#include "hmd/sim/output.hpp"
#include "hmd/sim/random.hpp"
#include "hmd/sim/render_job.hpp"
#include "hmd/sim/scene_file.hpp"

namespace hmd::calib {
namespace fs = std::filesystem;
namespace {

std::string assign(const std::string& key, double value) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "%s=%.4f", key.c_str(), value);
  return buffer;
}

struct Truth {
  std::optional<std::string> state;
  std::optional<Ellipse> ellipse;
  double visible_fraction = 0.0;
};

/// The label ellipse from labels.json and the ground-truth state recomputed from it and mask.png
/// beside it with sim::pupil_visibility (so sets rendered before a refinement of the states are
/// scored by the current definition).
Truth read_truth(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file.string() + ": cannot read the label file");
  sim::Labels labels;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    const nlohmann::json& pupil = j.at("pupil");
    const nlohmann::json& e = pupil.at("ellipse");
    if (!e.is_null()) {
      Ellipse el;
      el.center = Vec2(e.at("center_px").at(0).get<double>(), e.at("center_px").at(1).get<double>());
      el.semi_major = e.at("semi_axes_px").at(0).get<double>();
      el.semi_minor = e.at("semi_axes_px").at(1).get<double>();
      el.angle = e.at("angle_deg").get<double>() * std::numbers::pi / 180.0;
      labels.pupil_ellipse = el;
    }
    labels.pupil_edge_hidden = pupil.at("edge_hidden").get<int>();
  } catch (const nlohmann::json::exception& ex) {
    throw InputError(file.string() + ": not a rendered label file (hmdsim render's labels.json with " +
                     "pupil.ellipse and pupil.edge_hidden): " + ex.what());
  }
  const sim::GreyImage mask = sim::read_grey_image((file.parent_path() / "mask.png").string());
  const std::vector<std::uint8_t> classes(mask.pixels.begin(), mask.pixels.end());
  const nlohmann::json v = sim::pupil_visibility(labels, classes);
  Truth t;
  t.ellipse = labels.pupil_ellipse;
  if (!v["state"].is_null()) {
    t.state = v["state"].get<std::string>();
    t.visible_fraction = v["visible_fraction"].get<double>();
  }
  return t;
}

struct Accumulator {
  StateMetrics m;
  std::vector<double> errors;
  void add(const Truth& t, const nlohmann::json& result, const std::string& state) {
    ++m.frames;
    if (state == *t.state) ++m.state_agrees;
    const nlohmann::json& e = result.at("ellipse");
    if (e.is_null()) return;
    ++m.with_ellipse;
    const Vec2 c(e.at("center_px").at(0).get<double>(), e.at("center_px").at(1).get<double>());
    const double err = (c - t.ellipse->center).norm();
    errors.push_back(err);
    m.mean_position_px += err;
    m.mean_size_px += std::abs(e.at("semi_axes_px").at(0).get<double>() - t.ellipse->semi_major) +
                      std::abs(e.at("semi_axes_px").at(1).get<double>() - t.ellipse->semi_minor);
    m.detected_2px += err <= 2.0;
    m.detected_5px += err <= 5.0;
    m.detected_10px += err <= 10.0;
  }
  StateMetrics finish() {
    StateMetrics out = m;
    if (out.with_ellipse > 0) {
      out.mean_position_px /= out.with_ellipse;
      out.mean_size_px /= out.with_ellipse;
      std::sort(errors.begin(), errors.end());
      const size_t n = errors.size();
      out.median_position_px = n % 2 ? errors[n / 2] : 0.5 * (errors[n / 2 - 1] + errors[n / 2]);
    }
    if (out.frames > 0) {
      out.detected_2px /= out.frames;
      out.detected_5px /= out.frames;
      out.detected_10px /= out.frames;
    }
    return out;
  }
};

nlohmann::json metrics_json(const StateMetrics& m) {
  return {{"frames", m.frames},
          {"with_ellipse", m.with_ellipse},
          {"mean_position_error_px", m.mean_position_px},
          {"median_position_error_px", m.median_position_px},
          {"mean_size_error_px", m.mean_size_px},
          {"detection_rate", {{"2px", m.detected_2px}, {"5px", m.detected_5px}, {"10px", m.detected_10px}}},
          {"state_agrees", m.state_agrees}};
}

}  // namespace

double visibility_bin_edge(int b) {
  return sim::kClosedBelow + (1.0 - sim::kClosedBelow) * b / kVisibilityBins;
}

std::vector<EvalFramePlan> plan_pupil_eval_set(int count, std::uint64_t seed) {
  std::vector<EvalFramePlan> plan;
  for (int i = 0; i < count; ++i) {
    sim::Rng rng(seed, static_cast<std::uint64_t>(i));
    EvalFramePlan f;
    char id[32];
    std::snprintf(id, sizeof id, "frame_%04d", i);
    f.id = id;
    f.seed = rng.next();
    // Gaze uniform over the disc of 36° eccentricity (beyond it the lens rim cuts the pupil).
    const double ecc = 36.0 * std::sqrt(rng.uniform()), azimuth = 2.0 * std::numbers::pi * rng.uniform();
    const double pupil = 2.0 + 6.0 * rng.uniform();
    const double kind = rng.uniform(), u = rng.uniform();
    const double openness = kind < 0.15 ? 0.08 * u : kind < 0.40 ? 0.25 + 0.35 * u : 0.65 + 0.35 * u;
    const double exposure = 0.35 * (0.7 + 0.6 * rng.uniform());
    f.overrides = {assign("eye.yaw_deg", ecc * std::cos(azimuth)),
                   assign("eye.pitch_deg", ecc * std::sin(azimuth)),
                   assign("eye.pupil_diameter_mm", pupil),
                   assign("eye.eyelid_openness", openness),
                   "eye.iris_pattern_seed=" + std::to_string(1 + i),
                   assign("headset.camera.sensor.exposure_ms", exposure)};
    plan.push_back(f);
  }
  return plan;
}

void generate_pupil_eval_set(const std::string& scene_file, const std::string& dir,
                             const EvalSetOptions& options, const std::function<void(int, int)>& progress) {
  if (options.frames < 1)
    throw InputError("--frames: must be at least 1, got " + std::to_string(options.frames));
  const sim::Scene base = sim::load_scene_file(scene_file);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) throw InputError(dir + ": cannot create the output directory");
  const std::vector<EvalFramePlan> plan = plan_pupil_eval_set(options.frames, options.seed);
  // Every frame's scene is loaded first, so a bad override stops the run before any rendering.
  std::vector<sim::Scene> scenes;
  for (const EvalFramePlan& f : plan) scenes.push_back(sim::load_scene_file(scene_file, f.overrides));
  sim::write_png8((fs::path(dir) / "lens_mask.png").string(), base.camera.intrinsics.width,
                  base.camera.intrinsics.height, sim::compute_lens_mask(base));
  nlohmann::json doc = {{"format", "hmdsim.pupil-eval-set/1"},
                        {"scene_file", scene_file},
                        {"seed", options.seed},
                        {"spp", options.spp},
                        {"frames", nlohmann::json::array()}};
  for (const EvalFramePlan& f : plan)
    doc["frames"].push_back({{"id", f.id}, {"seed", f.seed}, {"set", f.overrides}});
  sim::write_file_atomically((fs::path(dir) / "plan.json").string(), doc.dump(2) + "\n");
  for (size_t i = 0; i < plan.size(); ++i) {
    const fs::path frame_dir = fs::path(dir) / plan[i].id;
    if (!fs::exists(frame_dir / "labels.json")) {
      fs::create_directories(frame_dir);
      sim::RenderJob job;
      job.output_dir = frame_dir.string();
      job.options.spp = options.spp;
      job.options.seed = plan[i].seed;
      job.options.threads = options.threads;
      job.write_exr = false;
      sim::run_render_job(scenes[i], job);
    }
    if (progress) progress(static_cast<int>(i) + 1, static_cast<int>(plan.size()));
  }
}

PupilEvaluation evaluate_pupil_results(const std::string& results_file, const std::string& labels_dir) {
  std::ifstream in(results_file);
  if (!in) throw InputError(results_file + ": cannot read the results file");
  PupilEvaluation ev;
  Accumulator visible, occluded, open;
  std::array<Accumulator, kVisibilityBins> by_visibility;
  std::string line;
  int number = 0, timed = 0;
  double time_sum = 0.0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = results_file + ":" + std::to_string(number);
    nlohmann::json r;
    try {
      r = nlohmann::json::parse(line);
      const std::string image = r.at("image").get<std::string>();
      const std::string method = r.at("method").get<std::string>();
      const std::string state = r.at("state").get<std::string>();
      if (ev.method.empty()) ev.method = method;
      if (method != ev.method)
        throw InputError(where + ": method \"" + method + "\" differs from \"" + ev.method +
                         "\" above; evaluate one method a file");
      const std::string id = fs::path(image).parent_path().filename().string();
      const Truth t = read_truth(fs::path(labels_dir) / id / "labels.json");
      const double ms = r.at("time_ms").get<double>();
      time_sum += ms;
      ++timed;
      ev.max_time_ms = std::max(ev.max_time_ms, ms);
      if (!t.state || !t.ellipse) {
        ++ev.unlabelled;
      } else if (*t.state == "closed") {
        ++ev.closed_frames;
        ev.closed_detected += state == "closed";
      } else if (*t.state == "pupil_hidden") {
        ++ev.hidden_frames;
        ev.hidden_without_ellipse += r.at("ellipse").is_null();
      } else {
        (*t.state == "visible" ? visible : occluded).add(t, r, state);
        if (*t.state == "partially_occluded") {
          const double f = (t.visible_fraction - sim::kClosedBelow) / (1.0 - sim::kClosedBelow);
          by_visibility[std::clamp(static_cast<int>(f * kVisibilityBins), 0, kVisibilityBins - 1)].add(t, r,
                                                                                                       state);
        }
        open.add(t, r, state);
        ev.open_called_closed += state == "closed";
      }
    } catch (const nlohmann::json::exception& ex) {
      throw InputError(where + ": not a tracker result (hmdsim track's JSON lines): " + ex.what());
    }
  }
  if (timed == 0) throw InputError(results_file + ": no results in the file");
  ev.visible = visible.finish();
  ev.occluded = occluded.finish();
  ev.open = open.finish();
  for (int b = 0; b < kVisibilityBins; ++b) ev.occluded_by_visibility[b] = by_visibility[b].finish();
  ev.mean_time_ms = time_sum / timed;
  return ev;
}

nlohmann::json to_json(const PupilEvaluation& e) {
  return {{"method", e.method},
          {"visible", metrics_json(e.visible)},
          {"partially_occluded", metrics_json(e.occluded)},
          {"open", metrics_json(e.open)},
          {"partially_occluded_by_visible_fraction",
           [&] {
             nlohmann::json bins = nlohmann::json::array();
             for (int b = 0; b < kVisibilityBins; ++b) {
               nlohmann::json m = metrics_json(e.occluded_by_visibility[b]);
               m["visible_fraction"] = {visibility_bin_edge(b), visibility_bin_edge(b + 1)};
               bins.push_back(m);
             }
             return bins;
           }()},
          {"closed",
           {{"frames", e.closed_frames},
            {"classified_closed", e.closed_detected},
            {"accuracy", e.closed_frames ? static_cast<double>(e.closed_detected) / e.closed_frames : 0.0}}},
          {"pupil_hidden", {{"frames", e.hidden_frames}, {"without_ellipse", e.hidden_without_ellipse}}},
          {"open_called_closed", e.open_called_closed},
          {"unlabelled", e.unlabelled},
          {"time_ms", {{"mean", e.mean_time_ms}, {"max", e.max_time_ms}}}};
}

std::string format_evaluation(const PupilEvaluation& e) {
  std::string out = "method " + e.method + "\n";
  char buffer[256];
  out += "state               frames  ellipse  eps_pos  median  eps_size  det@2px  det@5px  det@10px\n";
  const auto row = [&](const char* name, const StateMetrics& m) {
    std::snprintf(buffer, sizeof buffer, "%-18s  %6d  %7d  %7.2f  %6.2f  %8.2f  %6.1f%%  %6.1f%%  %7.1f%%\n",
                  name, m.frames, m.with_ellipse, m.mean_position_px, m.median_position_px, m.mean_size_px,
                  100 * m.detected_2px, 100 * m.detected_5px, 100 * m.detected_10px);
    out += buffer;
  };
  row("visible", e.visible);
  row("partially_occluded", e.occluded);
  row("open (both)", e.open);
  for (int b = 0; b < kVisibilityBins; ++b) {
    char name[48];
    std::snprintf(name, sizeof name, "  occluded %.1f-%.1f", visibility_bin_edge(b),
                  visibility_bin_edge(b + 1));
    row(name, e.occluded_by_visibility[b]);
  }
  std::snprintf(buffer, sizeof buffer,
                "closed: %d of %d classified closed (%.1f%%); open frames called closed: %d\n"
                "pupil hidden by a lid (eye open): %d of %d without an ellipse; unlabelled: %d\n"
                "time: mean %.2f ms, max %.2f ms a frame\n",
                e.closed_detected, e.closed_frames,
                e.closed_frames ? 100.0 * e.closed_detected / e.closed_frames : 0.0, e.open_called_closed,
                e.hidden_without_ellipse, e.hidden_frames, e.unlabelled, e.mean_time_ms, e.max_time_ms);
  return out + buffer;
}

}  // namespace hmd::calib
