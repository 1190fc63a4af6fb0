#include "hmd/calib/pupil_eval.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>

#include "hmd/core/error.hpp"
#include "hmd/core/image_io.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/sim/lens_mask.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/random.hpp"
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

/// An ellipse as labels.json and `hmdsim track` write it (center_px, semi_axes_px, angle_deg);
/// throws nlohmann::json::exception for a missing field.
Ellipse ellipse_from_json(const nlohmann::json& e) {
  Ellipse el;
  el.center = Vec2(e.at("center_px").at(0).get<double>(), e.at("center_px").at(1).get<double>());
  el.semi_major = e.at("semi_axes_px").at(0).get<double>();
  el.semi_minor = e.at("semi_axes_px").at(1).get<double>();
  el.angle = e.at("angle_deg").get<double>() * std::numbers::pi / 180.0;
  return el;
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
  std::error_code ec;
  if (!fs::exists(file, ec)) throw InputError(file.string() + ": cannot read the label file (it does not exist)");
  sim::Labels labels;
  const core::JsonDocument doc = core::JsonDocument::from_file(file.string());  // strict: a regular file, bounded
  try {
    const nlohmann::json& j = doc.root();
    const nlohmann::json& pupil = j.at("pupil");
    const nlohmann::json& e = pupil.at("ellipse");
    if (!e.is_null()) labels.pupil_ellipse = ellipse_from_json(e);
    labels.pupil_edge_hidden = pupil.at("edge_hidden").get<int>();
  } catch (const nlohmann::json::exception& ex) {
    throw InputError(file.string() + ": not a rendered label file (hmdsim render's labels.json with " +
                     "pupil.ellipse and pupil.edge_hidden): " + ex.what());
  }
  const core::GreyImage mask = core::read_grey_image((file.parent_path() / "mask.png").string());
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

/// One line of tracker output, as the metrics need it.
struct TrackedFrame {
  std::string image, state;
  std::optional<Ellipse> ellipse;
  double confidence = 0.0, time_ms = 0.0;
};

struct Accumulator {
  StateMetrics m;
  std::vector<double> errors;
  /// `truth_center` with `truth_axes` (semi-major, semi-minor) when known.
  void add(const Vec2& truth_center, const std::optional<std::pair<double, double>>& truth_axes,
           const std::string& truth_state, const TrackedFrame& r) {
    ++m.frames;
    if (r.state == truth_state) ++m.state_agrees;
    if (!r.ellipse) return;
    ++m.with_ellipse;
    const double err = (r.ellipse->center - truth_center).norm();
    errors.push_back(err);
    m.mean_position_px += err;
    if (truth_axes) {
      ++m.sized;
      m.mean_size_px += std::abs(r.ellipse->semi_major - truth_axes->first) +
                        std::abs(r.ellipse->semi_minor - truth_axes->second);
    }
    m.detected_2px += err <= 2.0;
    m.detected_5px += err <= 5.0;
    m.detected_10px += err <= 10.0;
    if (err <= 5.0) {
      m.mean_position_5px += err;
      m.mean_offset_px += r.ellipse->center - truth_center;
    }
  }
  StateMetrics finish() {
    StateMetrics out = m;
    if (out.with_ellipse > 0) {
      out.mean_position_px /= out.with_ellipse;
      std::sort(errors.begin(), errors.end());
      const size_t n = errors.size();
      out.median_position_px = n % 2 ? errors[n / 2] : 0.5 * (errors[n / 2 - 1] + errors[n / 2]);
    }
    if (out.sized > 0) out.mean_size_px /= out.sized;
    if (out.detected_5px > 0) {
      out.mean_position_5px /= out.detected_5px;
      out.mean_offset_px /= out.detected_5px;
    }
    if (out.frames > 0) {
      out.detected_2px /= out.frames;
      out.detected_5px /= out.frames;
      out.detected_10px /= out.frames;
    }
    return out;
  }
};

/// The reliability table: each reported ellipse's confidence against whether it lies within 5 px of
/// a true pupil.
struct Reliability {
  std::array<ConfidenceBin, kConfidenceBins> bins;
  Reliability() {
    for (int b = 0; b < kConfidenceBins; ++b) {
      bins[b].lo = static_cast<double>(b) / kConfidenceBins;
      bins[b].hi = static_cast<double>(b + 1) / kConfidenceBins;
    }
  }
  void add(double confidence, bool right) {
    ConfidenceBin& b = bins[static_cast<size_t>(std::clamp(static_cast<int>(confidence * kConfidenceBins), 0,
                                                            kConfidenceBins - 1))];
    ++b.ellipses;
    b.mean_confidence += confidence;
    b.within_5px += right;
  }
  void finish(PupilEvaluation& ev) {
    int total = 0;
    for (const ConfidenceBin& b : bins) total += b.ellipses;
    ev.calibration_error = 0.0;
    for (ConfidenceBin& b : bins) {
      if (b.ellipses == 0) continue;
      b.mean_confidence /= b.ellipses;
      b.within_5px /= b.ellipses;
      ev.calibration_error += std::abs(b.mean_confidence - b.within_5px) * b.ellipses / total;
    }
    ev.reliability = bins;
  }
};

/// Reads every line of `hmdsim track` output, checks that one method made them all, and hands each
/// frame to `use`; sets the method and the times. Throws InputError naming the file and line.
template <class Use>
void read_results(const std::string& results_file, PupilEvaluation& ev, const Use& use) {
  core::require_regular_file(results_file);
  std::ifstream in(results_file);
  if (!in) throw InputError(results_file + ": cannot read the results file");
  std::string line;
  int number = 0, timed = 0;
  double time_sum = 0.0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = results_file + ":" + std::to_string(number);
    try {
      const nlohmann::json r = nlohmann::json::parse(line);
      TrackedFrame t;
      t.image = r.at("image").get<std::string>();
      const std::string method = r.at("method").get<std::string>();
      t.state = r.at("state").get<std::string>();
      t.confidence = r.value("confidence", 0.0);
      if (ev.method.empty()) ev.method = method;
      if (method != ev.method)
        throw InputError(where + ": method " + core::quoted(method) + " differs from " + core::quoted(ev.method) +
                         " above; evaluate one method a file");
      const nlohmann::json& e = r.at("ellipse");
      if (!e.is_null()) t.ellipse = ellipse_from_json(e);
      t.time_ms = r.at("time_ms").get<double>();
      time_sum += t.time_ms;
      ++timed;
      ev.max_time_ms = std::max(ev.max_time_ms, t.time_ms);
      use(t, where);
    } catch (const nlohmann::json::exception& ex) {
      throw InputError(where + ": not a tracker result (hmdsim track's JSON lines): " + ex.what());
    }
  }
  if (timed == 0) throw InputError(results_file + ": no results in the file");
  ev.mean_time_ms = time_sum / timed;
}

nlohmann::json metrics_json(const StateMetrics& m) {
  return {{"frames", m.frames},
          {"with_ellipse", m.with_ellipse},
          {"mean_position_error_px", m.mean_position_px},
          {"median_position_error_px", m.median_position_px},
          {"mean_position_error_within_5px", m.mean_position_5px},
          {"mean_offset_within_5px", {m.mean_offset_px.x(), m.mean_offset_px.y()}},
          {"mean_size_error_px", m.mean_size_px},
          {"sized", m.sized},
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
    core::Rng rng(seed, static_cast<std::uint64_t>(i));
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
    throw ParameterError("frames", "must be at least 1, got " + std::to_string(options.frames));
  const sim::Scene base = sim::load_scene_file(scene_file);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) throw InputError(dir + ": cannot create the output directory");
  const std::vector<EvalFramePlan> plan = plan_pupil_eval_set(options.frames, options.seed);
  // Every frame's scene is loaded first, so a bad override stops the run before any rendering.
  std::vector<sim::Scene> scenes;
  for (const EvalFramePlan& f : plan) scenes.push_back(sim::load_scene_file(scene_file, f.overrides));
  core::write_png8((fs::path(dir) / "lens_mask.png").string(), base.camera.intrinsics.width,
                  base.camera.intrinsics.height, sim::compute_lens_mask(base));
  nlohmann::json doc = {{"format", "hmdsim.pupil-eval-set/1"},
                        {"scene_file", scene_file},
                        {"seed", options.seed},
                        {"spp", options.spp},
                        {"frames", nlohmann::json::array()}};
  for (const EvalFramePlan& f : plan)
    doc["frames"].push_back({{"id", f.id}, {"seed", f.seed}, {"set", f.overrides}});
  core::write_file_atomically((fs::path(dir) / "plan.json").string(), doc.dump(2) + "\n");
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
  PupilEvaluation ev;
  ev.truth = "rendered labels";
  Accumulator visible, occluded, open;
  std::array<Accumulator, kVisibilityBins> by_visibility;
  Reliability reliability;
  read_results(results_file, ev, [&](const TrackedFrame& r, const std::string&) {
    const std::string id = fs::path(r.image).parent_path().filename().string();
    const Truth t = read_truth(fs::path(labels_dir) / id / "labels.json");
    if (!t.state || !t.ellipse) {
      ++ev.unlabelled;
      return;
    }
    const bool open_eye = *t.state == "visible" || *t.state == "partially_occluded";
    if (r.ellipse)
      reliability.add(r.confidence, open_eye && (r.ellipse->center - t.ellipse->center).norm() <= 5.0);
    if (*t.state == "closed") {
      ++ev.closed_frames;
      ev.closed_detected += r.state == "closed";
      ev.closed_without_ellipse += !r.ellipse;
    } else if (*t.state == "pupil_hidden") {
      ++ev.hidden_frames;
      ev.hidden_without_ellipse += !r.ellipse;
    } else {
      const std::pair<double, double> axes(t.ellipse->semi_major, t.ellipse->semi_minor);
      (*t.state == "visible" ? visible : occluded).add(t.ellipse->center, axes, *t.state, r);
      if (*t.state == "partially_occluded") {
        const double f = (t.visible_fraction - sim::kClosedBelow) / (1.0 - sim::kClosedBelow);
        by_visibility[std::clamp(static_cast<int>(f * kVisibilityBins), 0, kVisibilityBins - 1)].add(
            t.ellipse->center, axes, *t.state, r);
      }
      open.add(t.ellipse->center, axes, *t.state, r);
      ev.open_called_closed += r.state == "closed";
    }
  });
  ev.visible = visible.finish();
  ev.occluded = occluded.finish();
  ev.open = open.finish();
  for (int b = 0; b < kVisibilityBins; ++b) ev.occluded_by_visibility[b] = by_visibility[b].finish();
  reliability.finish(ev);
  return ev;
}

namespace {

/// One row of a ground-truth table.
struct TableRow {
  std::optional<Vec2> center;  ///< nullopt: no pupil in the frame
  std::optional<std::pair<double, double>> semi_axes;
  std::string state;  ///< visible, partially_occluded, closed or empty
  bool tracked = false;
};

/// The fields of one CSV line (no quoting: the table's paths hold no commas).
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out(1);
  for (char ch : line) {
    if (ch == ',')
      out.emplace_back();
    else if (ch != '\r')
      out.back() += ch;
  }
  return out;
}

double table_number(const std::string& text, const std::string& where, const char* column) {
  try {
    size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw InputError(where + ": column " + column + ": expected a finite number, found " + core::quoted(text));
}

/// Reads the table, keyed by the canonical path of each image.
std::map<std::string, TableRow> read_table(const std::string& table_file) {
  core::require_regular_file(table_file);
  std::ifstream in(table_file);
  if (!in) throw InputError(table_file + ": cannot read the ground-truth table");
  const fs::path base = fs::path(table_file).has_parent_path() ? fs::path(table_file).parent_path() : ".";
  static const std::vector<std::string> kColumns = {"image_path", "cx", "cy", "major", "minor", "angle_deg"};
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header = split_csv(line);
  const bool with_state = header.size() == 7 && header[6] == "state";
  if (!with_state) header.resize(std::min(header.size(), kColumns.size() + 1));
  if (std::vector<std::string>(header.begin(), header.begin() + std::min(header.size(), kColumns.size())) !=
          kColumns ||
      (header.size() == 7 && !with_state))
    throw InputError(table_file + ":1: expected the header image_path,cx,cy,major,minor,angle_deg[,state]");
  std::map<std::string, TableRow> rows;
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = table_file + ":" + std::to_string(number);
    const std::vector<std::string> f = split_csv(line);
    if (f.size() != (with_state ? 7u : 6u))
      throw InputError(where + ": expected " + std::to_string(with_state ? 7 : 6) + " columns, found " +
                       std::to_string(f.size()));
    if (f[0].empty()) throw InputError(where + ": column image_path is empty");
    TableRow row;
    if (!f[1].empty() || !f[2].empty()) {
      row.center = Vec2(table_number(f[1], where, "cx"), table_number(f[2], where, "cy"));
      if (!f[3].empty() || !f[4].empty()) {
        const double major = table_number(f[3], where, "major"), minor = table_number(f[4], where, "minor");
        if (!(minor > 0.0) || major < minor)
          throw InputError(where + ": columns major, minor: expected full axes with major ≥ minor > 0");
        row.semi_axes = std::pair<double, double>(0.5 * major, 0.5 * minor);
      }
    }
    if (with_state) {
      row.state = f[6];
      if (!row.state.empty() && row.state != "visible" && row.state != "partially_occluded" &&
          row.state != "closed")
        throw InputError(where + ": column state: expected visible, partially_occluded, closed or nothing, found " +
                         core::quoted(row.state));
      if ((row.state == "closed") == row.center.has_value())
        throw InputError(where + ": column state: \"closed\" goes with an empty cx, and only it");
    }
    const std::string key = core::resolved_path((base / f[0]).string());
    if (!rows.emplace(key, row).second) throw InputError(where + ": image " + core::quoted(f[0]) + " is listed twice");
  }
  if (rows.empty()) throw InputError(table_file + ": no rows below the header");
  return rows;
}

}  // namespace

PupilEvaluation evaluate_pupil_results_against_table(const std::string& results_file,
                                                     const std::string& table_file) {
  std::map<std::string, TableRow> table = read_table(table_file);
  PupilEvaluation ev;
  ev.truth = "table";
  Accumulator visible, occluded, open;
  Reliability reliability;
  read_results(results_file, ev, [&](const TrackedFrame& r, const std::string& where) {
    const auto it = table.find(core::resolved_path(r.image));
    if (it == table.end())
      throw InputError(where + ": the image " + core::quoted(r.image) + " is not in " + table_file);
    TableRow& t = it->second;
    if (t.tracked) throw InputError(where + ": the image " + core::quoted(r.image) + " has a result above already");
    t.tracked = true;
    if (r.ellipse) reliability.add(r.confidence, t.center && (r.ellipse->center - *t.center).norm() <= 5.0);
    if (!t.center) {
      ++ev.closed_frames;
      ev.closed_detected += !r.ellipse;
      return;
    }
    if (t.state == "visible") visible.add(*t.center, t.semi_axes, t.state, r);
    if (t.state == "partially_occluded") occluded.add(*t.center, t.semi_axes, t.state, r);
    open.add(*t.center, t.semi_axes, t.state.empty() ? "visible" : t.state, r);
    ev.open_called_closed += !r.ellipse && r.state == "closed";
  });
  for (const auto& [image, row] : table) ev.untracked += !row.tracked;
  ev.visible = visible.finish();
  ev.occluded = occluded.finish();
  ev.open = open.finish();
  reliability.finish(ev);
  return ev;
}

nlohmann::json to_json(const PupilEvaluation& e) {
  const bool table = e.truth == "table";
  nlohmann::json reliability = nlohmann::json::array();
  for (const ConfidenceBin& b : e.reliability)
    reliability.push_back({{"confidence", {b.lo, b.hi}},
                           {"ellipses", b.ellipses},
                           {"mean_confidence", b.mean_confidence},
                           {"within_5px", b.within_5px}});
  nlohmann::json j = {{"method", e.method},
                      {"truth", e.truth},
                      {"visible", metrics_json(e.visible)},
                      {"partially_occluded", metrics_json(e.occluded)},
                      {"open", metrics_json(e.open)},
                      {"open_called_closed", e.open_called_closed},
                      {"confidence_reliability", reliability},
                      {"confidence_calibration_error", e.calibration_error},
                      {"time_ms", {{"mean", e.mean_time_ms}, {"max", e.max_time_ms}}}};
  const double closed_share = e.closed_frames ? static_cast<double>(e.closed_detected) / e.closed_frames : 0.0;
  if (table) {
    j["no_pupil"] = {{"frames", e.closed_frames}, {"without_ellipse", e.closed_detected}, {"accuracy", closed_share}};
    j["untracked"] = e.untracked;
    return j;
  }
  nlohmann::json bins = nlohmann::json::array();
  for (int b = 0; b < kVisibilityBins; ++b) {
    nlohmann::json m = metrics_json(e.occluded_by_visibility[b]);
    m["visible_fraction"] = {visibility_bin_edge(b), visibility_bin_edge(b + 1)};
    bins.push_back(m);
  }
  j["partially_occluded_by_visible_fraction"] = bins;
  j["closed"] = {{"frames", e.closed_frames}, {"classified_closed", e.closed_detected},
                 {"without_ellipse", e.closed_without_ellipse}, {"accuracy", closed_share}};
  j["pupil_hidden"] = {{"frames", e.hidden_frames}, {"without_ellipse", e.hidden_without_ellipse}};
  j["unlabelled"] = e.unlabelled;
  return j;
}

std::string format_evaluation(const PupilEvaluation& e) {
  const bool table = e.truth == "table";
  std::string out = "method " + e.method + " against " + e.truth + "\n";
  char buffer[256];
  out += "state               frames  ellipse  eps_pos  median  eps_size  det@2px  det@5px  det@10px  eps_pos@5px\n";
  const auto row = [&](const char* name, const StateMetrics& m) {
    std::snprintf(buffer, sizeof buffer,
                  "%-18s  %6d  %7d  %7.2f  %6.2f  %8.2f  %6.1f%%  %6.1f%%  %7.1f%%  %11.2f\n", name, m.frames,
                  m.with_ellipse, m.mean_position_px, m.median_position_px, m.mean_size_px, 100 * m.detected_2px,
                  100 * m.detected_5px, 100 * m.detected_10px, m.mean_position_5px);
    out += buffer;
  };
  row("visible", e.visible);
  row("partially_occluded", e.occluded);
  row("open (both)", e.open);
  std::snprintf(buffer, sizeof buffer, "mean offset of the detections within 5 px (detected - true): %+.2f, %+.2f px\n",
                e.open.mean_offset_px.x(), e.open.mean_offset_px.y());
  out += buffer;
  if (!table)
    for (int b = 0; b < kVisibilityBins; ++b) {
      char name[48];
      std::snprintf(name, sizeof name, "  occluded %.1f-%.1f", visibility_bin_edge(b), visibility_bin_edge(b + 1));
      row(name, e.occluded_by_visibility[b]);
    }
  const double closed_pct = e.closed_frames ? 100.0 * e.closed_detected / e.closed_frames : 0.0;
  if (table)
    std::snprintf(buffer, sizeof buffer,
                  "no pupil: %d of %d answered without an ellipse (%.1f%%); open frames called closed: %d\n"
                  "rows without a result: %d\n",
                  e.closed_detected, e.closed_frames, closed_pct, e.open_called_closed, e.untracked);
  else
    std::snprintf(buffer, sizeof buffer,
                  "closed: %d of %d classified closed (%.1f%%), %d without an ellipse; open frames called closed: %d\n"
                  "pupil hidden by a lid (eye open): %d of %d without an ellipse; unlabelled: %d\n",
                  e.closed_detected, e.closed_frames, closed_pct, e.closed_without_ellipse, e.open_called_closed,
                  e.hidden_without_ellipse,
                  e.hidden_frames, e.unlabelled);
  out += buffer;
  out += "confidence   ellipses  mean  within 5 px\n";
  for (const ConfidenceBin& b : e.reliability) {
    std::snprintf(buffer, sizeof buffer, "%.1f-%.1f      %8d  %4.2f  %10.1f%%\n", b.lo, b.hi, b.ellipses,
                  b.mean_confidence, 100 * b.within_5px);
    out += buffer;
  }
  std::snprintf(buffer, sizeof buffer, "calibration error %.3f\ntime: mean %.2f ms, max %.2f ms a frame\n",
                e.calibration_error, e.mean_time_ms, e.max_time_ms);
  return out + buffer;
}

}  // namespace hmd::calib
