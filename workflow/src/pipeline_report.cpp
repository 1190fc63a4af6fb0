#include "pipeline_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>

#include "hmd/core/html_page.hpp"
#include "hmd/core/output.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/workflow/distortion_jobs.hpp"
#include "report_plots.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;
constexpr double kNone = std::numeric_limits<double>::quiet_NaN();

std::string fixed(double v, int digits) {
  if (std::isnan(v)) return "—";
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", digits, std::abs(v) < 1e-12 ? 0.0 : v);
  return text;
}

/// Rounding residue (a yaw of −7e-15° from an exact 0) shown as the 0 it is.
double shown(double v) {
  return std::abs(v) < 1e-12 ? 0.0 : v;
}

/// `doc` at `pointer` as a number, or NaN when it is absent (a step that did not run).
double at(const nlohmann::json& doc, const std::string& pointer) {
  const nlohmann::json::json_pointer p(pointer);
  return doc.contains(p) && doc.at(p).is_number() ? doc.at(p).get<double>() : kNone;
}

/// One recovered quantity judged against its goal: which step recovered it, its 1σ from that
/// step's file, recovered − true, and the goal.
struct Check {
  std::string step, quantity, unit;
  double nominal = kNone, truth = kNone, recovered = kNone, sd = kNone;
  std::optional<Goal> goal;
  double error() const { return recovered - truth; }
  double limit() const { return goal ? (goal->relative ? goal->limit * std::abs(truth) : goal->limit) : kNone; }
  /// "pass", "FAIL" or "—" (no goal or no truth to judge by).
  std::string verdict() const {
    if (!goal || std::isnan(error())) return "—";
    return std::abs(error()) <= limit() ? "pass" : "FAIL";
  }
};

/// Where each compared quantity comes from: its step, the pointer of its 1σ in calibrate all's
/// report.json, and its goal (docs/calibration.md; the camera pose's is docs/pipeline.md's).
struct Source {
  const char* step;
  const char* sd;
  Goal goal;
};

const std::map<std::string, Source>& sources() {
  static const std::map<std::string, Source> s = {
      {"camera fx", {"1 camera intrinsics", "/camera/stddev/fx", {0.002, true}}},
      {"camera fy", {"1 camera intrinsics", "/camera/stddev/fy", {0.002, true}}},
      {"camera cx", {"1 camera intrinsics", "/camera/stddev/cx", {0.5}}},
      {"camera cy", {"1 camera intrinsics", "/camera/stddev/cy", {0.5}}},
      {"camera centre x", {"2 camera pose", "/camera_pose/position_sd_mm/0", {0.1}}},
      {"camera centre y", {"2 camera pose", "/camera_pose/position_sd_mm/1", {0.1}}},
      {"camera centre z", {"2 camera pose", "/camera_pose/position_sd_mm/2", {0.1}}},
      // The pose's σ are about the camera's own x and y axes; its view yaw and pitch are close to
      // rotations about them.
      {"camera view yaw", {"2 camera pose", "/camera_pose/rotation_sd_deg/1", {0.05}}},
      {"camera view pitch", {"2 camera pose", "/camera_pose/rotation_sd_deg/0", {0.05}}},
      {"mirror centre x", {"2 mirror pose", "/mirror/center_sd_mm/0", {0.1}}},
      {"mirror centre y", {"2 mirror pose", "/mirror/center_sd_mm/1", {0.1}}},
      {"mirror centre z", {"2 mirror pose", "/mirror/center_sd_mm/2", {0.1}}},
      {"mirror tilt", {"2 mirror pose", "/mirror/tilt_sd_deg", {0.05}}},
      {"lens vertex x", {"5 lens holder", "/lens_holder/vertex_sd_mm/0", {0.1}}},
      {"lens vertex y", {"5 lens holder", "/lens_holder/vertex_sd_mm/1", {0.1}}},
      {"lens vertex z", {"5 lens holder", "/lens_holder/vertex_sd_mm/2", {0.1}}},
      {"lens yaw", {"5 lens holder", "/lens_holder/yaw_sd_deg", {0.2}}},
      {"lens pitch", {"5 lens holder", "/lens_holder/pitch_sd_deg", {0.2}}},
      {"eye centre x", {"6 eye", "/eye/eye_center_sd_mm/0", {0.3}}},
      {"eye centre y", {"6 eye", "/eye/eye_center_sd_mm/1", {0.3}}},
      {"eye centre z", {"6 eye", "/eye/eye_center_sd_mm/2", {0.3}}},
  };
  return s;
}

/// The IOR set of `report` at `nm` (null when absent).
const nlohmann::json* ior_at(const nlohmann::json& report, double nm) {
  if (!report.contains("ior")) return nullptr;
  for (const nlohmann::json& i : report["ior"])
    if (std::abs(i.value("wavelength_nm", 0.0) - nm) < 1e-6) return &i;
  return nullptr;
}

/// Every judged quantity of one eye: the compared values with their σ and goal, then the eye-to-
/// lens distance and the lens profile's surface error, which the comparison does not cover.
std::vector<Check> checks_of(const EyeRun& e, const nlohmann::json& report) {
  std::vector<Check> checks;
  for (const sim::ComparedValue& v : e.compared) {
    Check c{"", v.name, v.unit, v.nominal, v.truth, v.recovered, kNone, std::nullopt};
    if (const auto s = sources().find(v.name); s != sources().end()) {
      c.step = s->second.step;
      c.sd = at(report, s->second.sd);
      c.goal = s->second.goal;
    } else if (v.name.rfind("lens IOR at ", 0) == 0) {
      c.step = "4 lens IOR";
      const double nm = std::stod(v.name.substr(12));
      if (const nlohmann::json* i = ior_at(report, nm)) c.sd = at(*i, "/ior_sd");
      c.goal = Goal{0.002};
    }
    checks.push_back(c);
  }
  if (report.contains("eye")) {
    Check d{"6 eye", "eye-to-lens distance", "mm", kNone, kNone, at(report, "/eye/eye_to_lens_mm"),
            at(report, "/eye/eye_to_lens_sd_mm"), Goal{0.2}};
    d.truth = d.recovered - at(report, "/eye/error_vs_truth/eye_to_lens_mm");
    checks.push_back(d);
  }
  for (const char* side : {"eye_side", "display_side"}) {
    const double rms = at(report, std::string("/lens_profile/error_vs_truth/") + side + "_rms_um");
    if (std::isnan(rms)) continue;
    const std::string name = std::string(side[0] == 'e' ? "eye" : "display") + "-side surface error (RMS)";
    checks.push_back({"3 lens profile", name, "µm", kNone, 0.0, rms, kNone, Goal{5.0}});
  }
  return checks;
}

/// Digits shown for a quantity: IORs to 1e-5, the rest to 1e-3.
int digits_of(const std::string& unit) {
  return unit.empty() ? 5 : 3;
}

std::string goal_text(const Check& c) {
  if (!c.goal) return "—";
  if (c.goal->relative) return "±" + fixed(100.0 * c.goal->limit, 1) + " %";
  return "±" + fixed(c.goal->limit, c.unit.empty() ? 3 : c.goal->limit < 0.1 ? 2 : 1) + (c.unit.empty() ? "" : " " + c.unit);
}

/// The size of the array at `pointer` (0 when absent).
int size_at(const nlohmann::json& doc, const std::string& pointer) {
  const nlohmann::json::json_pointer p(pointer);
  return doc.contains(p) && doc.at(p).is_array() ? static_cast<int>(doc.at(p).size()) : 0;
}

std::string whole(double v) {
  return std::isnan(v) ? "—" : std::to_string(std::lround(v));
}

/// Per step: its residual, the data it used and left out, and whether its quantities met their goals.
std::vector<std::vector<std::string>> step_rows(const nlohmann::json& r, const std::vector<Check>& checks) {
  const auto result = [&](const std::string& step) {
    int judged = 0, failed = 0;
    for (const Check& c : checks)
      if (c.step.rfind(step, 0) == 0 && c.verdict() != "—") {
        ++judged;
        failed += c.verdict() == "FAIL";
      }
    return judged == 0 ? std::string("—") : failed ? std::string("FAIL") : std::string("pass");
  };
  std::vector<std::vector<std::string>> rows;
  if (r.contains("camera")) {
    const int used = size_at(r, "/camera/views"), rejected = size_at(r, "/camera/rejected");
    rows.push_back({"1 camera intrinsics", "reprojection RMS " + fixed(at(r, "/camera/rms_px"), 4) + " px",
                    std::to_string(used) + " of " + std::to_string(used + rejected) + " views",
                    std::to_string(rejected) + " views (listed below)", result("1 camera")});
  }
  for (const auto& [key, name] : {std::pair<const char*, const char*>{"camera_pose", "2 camera pose"},
                                  {"mirror", "2 mirror pose"}}) {
    if (!r.contains(key)) continue;
    const std::string k = key;
    rows.push_back({name, "reprojection RMS " + fixed(at(r, "/" + k + "/rms_px"), 4) + " px",
                    whole(at(r, "/" + k + "/frames_used")) + " frames", std::to_string(size_at(r, "/" + k + "/rejected")) + " frames",
                    result(name)});
  }
  if (r.contains("lens_profile"))
    rows.push_back({"3 lens profile",
                    "fit RMS " + fixed(at(r, "/lens_profile/eye_side/rms_um"), 2) + " / " +
                        fixed(at(r, "/lens_profile/display_side/rms_um"), 2) + " µm (eye / display side)",
                    whole(at(r, "/lens_profile/eye_side/points")) + " + " + whole(at(r, "/lens_profile/display_side/points")) +
                        " points",
                    whole(at(r, "/lens_profile/outliers")) + " outliers", result("3 lens profile")});
  if (r.contains("ior"))
    for (const nlohmann::json& i : r["ior"])
      rows.push_back({"4 lens IOR at " + fixed(at(i, "/wavelength_nm"), 0) + " nm",
                      "ring-edge RMS " + fixed(at(i, "/rms_px"), 4) + " px",
                      whole(at(i, "/edges_matched")) + " edges, " + std::to_string(size_at(i, "/views")) + " views",
                      "—", result("4 lens IOR")});
  if (r.contains("lens_holder")) {
    const double inner = at(r, "/lens_holder/edge_points/inner"), outer = at(r, "/lens_holder/edge_points/outer");
    rows.push_back({"5 lens holder", "edge RMS " + fixed(at(r, "/lens_holder/rms_px"), 4) + " px",
                    whole(inner + outer) + " ring-edge points", whole(at(r, "/lens_holder/edge_points/rejected")) + " points",
                    result("5 lens holder")});
  }
  if (r.contains("eye"))
    rows.push_back({"6 eye", "glint ring to pupil " + fixed(at(r, "/eye/registered_miss_px"), 3) + " px; glint LUT fit RMS " +
                                 fixed(at(r, "/eye/lut_polynomial_rms_px"), 3) + " px",
                    whole(at(r, "/eye/features/glints")) + " glints after " + whole(at(r, "/eye/registration_steps")) +
                        " registration frames",
                    "—", result("6 eye")});
  return rows;
}

/// The values of the display map and the histograms from gaze_eval.json.
struct GazePoints {
  std::vector<plots::MapPoint> map;
  std::vector<double> errors_deg;
  std::vector<Eigen::Vector2d> tracked_px;
};

GazePoints gaze_points(const nlohmann::json& gaze) {
  GazePoints g;
  for (const nlohmann::json& t : gaze["per_target"]) {
    const Eigen::Vector2d target(t["target_px"][0].get<double>(), t["target_px"][1].get<double>());
    std::optional<double> error;
    if (t.contains("angle_error_deg")) {
      error = t["angle_error_deg"].get<double>();
      g.errors_deg.push_back(*error);
    }
    g.map.push_back({target, error});
    if (t["pupil_px"].is_array()) g.tracked_px.emplace_back(t["pupil_px"][0].get<double>(), t["pupil_px"][1].get<double>());
  }
  return g;
}

/// A colour scale's top: 1° at least, else the largest value rounded up to a half.
double scale_top(const std::vector<double>& values) {
  double top = 1.0;
  for (double v : values) top = std::max(top, std::ceil(v * 2.0) / 2.0);
  return top;
}

const nlohmann::json& summary(const EyeRun& e) { return e.gaze["summary"]; }
const nlohmann::json& baseline(const EyeRun& e) { return e.gaze["baseline"]["summary"]; }

nlohmann::json gaze_line(const nlohmann::json& s) {
  return {{"median_deg", s["median_deg"]},          {"p95_deg", s["p95_deg"]}, {"max_deg", s["max_deg"]},
          {"median_screen_px", s["median_screen_px"]}, {"max_screen_px", s["max_screen_px"]},
          {"lost", s["lost"]},                      {"targets", s["targets"]}};
}

bool gaze_passes(const nlohmann::json& s) {
  return s["median_deg"].get<double>() <= kGazeMedianGoalDeg && s["p95_deg"].get<double>() <= kGazeP95GoalDeg &&
         s["lost"].get<int>() == 0;
}

std::string compared_csv(const std::vector<EyeRun>& eyes, const std::vector<std::vector<Check>>& checks) {
  std::string csv = "eye,quantity,unit,nominal,truth,recovered,error,nominal_error,sd,goal,result\n";
  for (size_t k = 0; k < eyes.size(); ++k)
    for (const Check& c : checks[k]) {
      char row[400];
      std::snprintf(row, sizeof row, "%s,%s,%s,%.9g,%.9g,%.9g,%.6g,%.6g,%.6g,%.6g,%s\n", eyes[k].side.c_str(),
                    c.quantity.c_str(), c.unit.c_str(), shown(c.nominal), shown(c.truth), shown(c.recovered),
                    shown(c.error()), shown(c.nominal - c.truth), c.sd, c.limit(),
                    c.verdict() == "—" ? "" : c.verdict() == "pass" ? "pass" : "fail");
      csv += row;
    }
  return csv;
}

/// The calibration fits' overlays present in an eye's folder, each with its caption.
std::vector<std::pair<std::string, std::string>> fit_images(const fs::path& d) {
  std::vector<std::pair<std::string, std::string>> fits;
  const auto first = [&](const char* folder, const std::string& caption) {
    std::vector<fs::path> files;
    std::error_code ec;
    for (const fs::directory_entry& entry : fs::directory_iterator(d / folder, ec))
      if (entry.path().extension() == ".png") files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    if (!files.empty()) fits.emplace_back(files.front().string(), caption);
  };
  first("camera_overlay", "1 camera intrinsics: found (green) and reprojected (red) features");
  first("pose_overlay", "2 camera pose: the display pattern");
  first("mirror_overlay", "2 mirror pose: the pattern on the mirror");
  std::vector<fs::path> ior;
  std::error_code ec;
  for (const fs::directory_entry& entry : fs::directory_iterator(d, ec))
    if (entry.is_directory() && entry.path().filename().string().rfind("ior-", 0) == 0) ior.push_back(entry.path());
  std::sort(ior.begin(), ior.end());
  for (const fs::path& p : ior) {
    const std::string name = p.filename().string();  // ior-560_overlay
    first(name.c_str(), "4 lens IOR at " + name.substr(4, name.find('_') - 4) +
                            " nm: measured (green) and synthesised (red) ring edges");
  }
  first("lens_holder_overlay", "5 lens holder: edge points (green) and the fitted ring (red)");
  first("eye_overlay", "6 eye: the registered frame, pupil and glints");
  return fits;
}

/// A form's residual from distortion_eval.json as table cells: the worst colour's p95 and max
/// (arcmin), its max on the panel (display px), the lateral colour left (px).
std::vector<std::string> residual_cells(const nlohmann::json& form) {
  double p95 = 0.0, max = 0.0, px = 0.0;
  for (const char* c : {"red", "green", "blue"}) {
    p95 = std::max(p95, form["arcmin"][c]["p95"].get<double>());
    max = std::max(max, form["arcmin"][c]["max"].get<double>());
    px = std::max(px, form["display_px"][c]["max"].get<double>());
  }
  return {fixed(p95, 2), fixed(max, 2), fixed(px, 3), fixed(form["lateral_colour_px"]["max"].get<double>(), 3)};
}

/// The display correction written beside the LUT, and what the nominal design's would leave
/// uncorrected on the built headset (docs/distortion.md).
void display_correction_section(core::HtmlPage& page, const EyeRun& e) {
  page.heading("Display correction (" + e.side + "/distortion.json)", 3);
  const nlohmann::json &c = e.distortion, &n = e.distortion_nominal;
  std::vector<std::vector<std::string>> rows;
  const auto row = [&](const std::string& what, const std::string& where, const nlohmann::json& form) {
    std::vector<std::string> r{what, where};
    for (std::string& cell : residual_cells(form)) r.push_back(std::move(cell));
    rows.push_back(std::move(r));
  };
  row("calibrated headset's mesh", "every visible point", c["mesh"]);
  row("calibrated headset's mesh", "regular field", c["regular_field"]["mesh"]);
  if (c["regular_field"].contains("mesh_cubic"))
    row("calibrated headset's mesh, read cubically", "regular field", c["regular_field"]["mesh_cubic"]);
  row("calibrated headset's Panotools fit", "regular field", c["regular_field"]["panotools"]);
  if (c.contains("gaze_blend")) {
    const std::string gazes = "regular field, " + std::to_string(c["gazes"].get<int>()) + " gazes";
    row("calibrated gaze meshes, blended", gazes, c["regular_field"]["gaze_blend"]);
    if (c["regular_field"].contains("gaze_blend_cubic"))
      row("calibrated gaze meshes, blended and read cubically", gazes, c["regular_field"]["gaze_blend_cubic"]);
    row("calibrated static mesh at those gazes (pupil swim)", "regular field", c["regular_field"]["gaze_static"]);
  }
  row("nominal design's mesh", "every visible point", n["mesh"]);
  row("nominal design's mesh", "regular field", n["regular_field"]["mesh"]);
  page.table({"correction", "held-out points", "p95 arcmin", "max arcmin", "max display px", "lateral colour max px"},
             rows);
  page.paragraph("Each correction against the exact chief rays of the built headset at held-out display points, in "
                 "the worst of red, green and blue; the regular field is where the view stretches at most twice as "
                 "fast as at its centre (beyond it the lens folds its view). The nominal design's rows are what a "
                 "correction without calibration would leave uncorrected. \"Read cubically\": the same vertices "
                 "interpolated per pixel (the UV maps, or a shader that samples the vertex grid) rather than by the "
                 "GPU's triangles. The issue's goals: 0.3 arcmin for the mesh, 0.3 px of lateral colour, 1 arcmin for "
                 "the gaze blend.");
  page.images({{(e.dir / "distortion_eval" / "mesh_residual.png").string(),
                "calibrated mesh: worst colour's error, green 0 to red at 0.3 arcmin"},
               {(e.dir / "distortion_eval" / "mesh_cubic_residual.png").string(),
                "calibrated mesh read cubically, same scale"},
               {(e.dir / "distortion_eval_nominal" / "mesh_residual.png").string(),
                "nominal design's mesh on the built headset, same scale"}},
              240);
}

void eye_section(core::HtmlPage& page, const EyeRun& e, const nlohmann::json& report, const std::vector<Check>& checks) {
  page.heading(e.side + " eye", 2);
  page.heading("Calibration steps", 3);
  page.table({"step", "residual", "data used", "left out", "result"}, step_rows(report, checks));
  if (report.contains("camera") && !report["camera"]["rejected"].empty()) {
    std::map<std::string, std::vector<std::string>> by_reason;
    for (const nlohmann::json& j : report["camera"]["rejected"])
      by_reason[j.value("reason", "?")].push_back(fs::path(j.value("image", "?")).stem().string());
    std::string left_out = "Views the camera step left out:";
    for (const auto& [reason, views] : by_reason) {
      left_out += " " + std::to_string(views.size()) + " because " + reason + " (";
      for (size_t k = 0; k < views.size(); ++k) left_out += (k ? ", " : "") + views[k];
      left_out += ");";
    }
    left_out.back() = '.';
    page.paragraph(left_out);
  }
  page.heading("True versus recovered", 3);
  page.paragraph("1σ is the step's own uncertainty (its file); the goal is docs/calibration.md's; a quantity passes "
                 "when |recovered − true| is within it. \"nominal − true\" is what the design alone would be off by.");
  std::vector<std::vector<std::string>> rows;
  for (const Check& c : checks) {
    const int d = digits_of(c.unit);
    rows.push_back({c.quantity, c.unit, fixed(c.nominal, d), fixed(c.truth, d), fixed(c.recovered, d), fixed(c.sd, d + 1),
                    fixed(c.error(), d + 1), fixed(c.nominal - c.truth, d + 1), goal_text(c), c.verdict()});
  }
  page.table({"quantity", "unit", "nominal", "true (built)", "recovered", "1σ", "recovered − true", "nominal − true",
              "goal", "result"},
             rows);

  page.heading("Gaze error on the display", 3);
  const gaze_lut::GazeLut lut = gaze_lut::read_gaze_lut((e.dir / "gaze.lut").string());
  const GazePoints g = gaze_points(e.gaze);
  const double w = lut.screen_px[0], h = lut.screen_px[1];
  page.figure(plots::value_map(g.map, w, h, scale_top(g.errors_deg), "display px", "angular error (°)"),
              "Each display target the built headset's eye looked at, coloured by the angular error of its gaze "
              "through the calibrated LUT (scale at right; hover for the value); blue ×: no pupil found. " +
                  std::to_string(g.map.size()) + " targets over the " + fixed(w, 0) + " × " + fixed(h, 0) +
                  " px display.");
  page.figure(plots::histogram(g.errors_deg, 12, "angular error (°)", kGazeP95GoalDeg),
              "Angular gaze errors of the targets; the dashed line is the 95th-percentile goal (" +
                  fixed(kGazeP95GoalDeg, 1) + "°).");
  if (report.contains("camera") && report["camera"].contains("views")) {
    std::vector<double> rms;
    for (const nlohmann::json& v : report["camera"]["views"]) rms.push_back(v["rms_px"].get<double>());
    page.figure(plots::histogram(rms, 10, "reprojection RMS per view (px)", 0.2),
                "Camera intrinsics: each used view's reprojection RMS; the dashed line is the 0.2 px goal.");
  }
  page.heading("The gaze LUT's coverage of the camera image", 3);
  std::vector<Eigen::Vector2d> samples;
  for (const gaze_lut::GazeLutSample& s : lut.samples) samples.push_back(s.pupil_px);
  const fs::path frame = e.dir / "samples" / "ahead" / "image.png";
  page.figure(plots::lut_coverage(samples, lut.triangles, g.tracked_px, lut.camera_px[0], lut.camera_px[1],
                                  fs::exists(frame) ? core::read_file(frame.string()) : std::string()),
              std::to_string(lut.samples.size()) + " samples and " + std::to_string(lut.triangles.size()) +
                  " triangles of the " + std::to_string(lut.camera_px[0]) + " × " + std::to_string(lut.camera_px[1]) +
                  " px eye-camera image, over the sample frame looking ahead; a tracked pupil outside the covered "
                  "area has no gaze.");
  display_correction_section(page, e);
  page.heading("Sample renders of the built headset, exact labels drawn", 3);
  page.paragraph("Green: the apparent pupil ellipse and the image of the pupil centre; yellow: pupil edge points (red "
                 "where a lid or the lens rim hides them); cyan: visible glints. Click an image for full size.");
  page.images(e.samples, 480);
  page.heading("Calibration fits", 3);
  page.paragraph("Click an image for full size.");
  page.images(fit_images(e.dir), 480);
}

}  // namespace

nlohmann::json write_pipeline_report(const std::vector<EyeRun>& eyes, const PipelineOptions& f,
                                     const nlohmann::json& stages, double seconds) {
  const fs::path out = f.output;
  const std::string pipeline_json = (out / "pipeline.json").string();
  std::vector<nlohmann::json> reports;
  std::vector<std::vector<Check>> checks;
  for (const EyeRun& e : eyes) {
    reports.push_back(nlohmann::json::parse(core::read_file((e.dir / "report.json").string())));
    checks.push_back(checks_of(e, reports.back()));
  }
  core::HtmlPage page("hmdsim pipeline: a simulated built headset, calibrated (seed " + std::to_string(f.seed) + ")");
  page.paragraph(
      "Each eye's headset was built from its nominal design with manufacturing and fitting deviations drawn from "
      "the tolerances (docs/pipeline.md). Its calibration captures were rendered, every calibration step recovered "
      "the headset from them and the nominal design alone, and the gaze LUT of the calibrated headset was evaluated "
      "on frames rendered from the built (true) headset.");
  page.heading("Result");
  std::vector<std::vector<std::string>> rows;
  for (size_t k = 0; k < eyes.size(); ++k) {
    const nlohmann::json& s = summary(eyes[k]);
    const nlohmann::json& b = baseline(eyes[k]);
    int judged = 0, passed = 0;
    for (const Check& c : checks[k])
      if (c.verdict() != "—") {
        ++judged;
        passed += c.verdict() == "pass";
      }
    rows.push_back({eyes[k].side, fixed(s["median_deg"].get<double>(), 3), fixed(s["p95_deg"].get<double>(), 3),
                    fixed(s["max_deg"].get<double>(), 3), fixed(s["median_screen_px"].get<double>(), 2),
                    fixed(s["max_screen_px"].get<double>(), 2), fixed(b["median_deg"].get<double>(), 3),
                    fixed(b["p95_deg"].get<double>(), 3),
                    std::to_string(s["lost"].get<int>()) + " of " + std::to_string(s["targets"].get<int>()),
                    std::to_string(passed) + " of " + std::to_string(judged), gaze_passes(s) ? "pass" : "FAIL",
                    passed == judged ? "pass" : "FAIL"});
  }
  page.table({"eye", "gaze error median °", "p95 °", "max °", "screen error median px", "max px",
              "nominal design's LUT: median °", "p95 °", "frames without a pupil", "quantities within their goal",
              "gaze", "calibration"},
             rows);
  page.paragraph("Gaze passes when the median angular error is at most " + fixed(kGazeMedianGoalDeg, 1) +
                 "° and the 95th percentile at most " + fixed(kGazeP95GoalDeg, 1) +
                 "° with every frame tracked (docs/lut-format.md); calibration passes when every recovered quantity "
                 "is within its goal (the tables below). The screen error is in display pixels.");
  // What holds when the user's headset moves: the table against the model-based gaze.
  page.heading("Robustness: the headset slipped after calibration");
  std::vector<std::vector<std::string>> robust;
  for (const EyeRun& e : eyes)
    for (const nlohmann::json* g : {&e.gaze, &e.gaze_slip, &e.gaze_user}) {
      const auto cell = [&](const char* key) -> std::string {
        if (key[0] != '\0' && !g->contains(key)) return "–";  // an evaluation written before it existed
        const nlohmann::json& m = key[0] == '\0' ? (*g)["summary"] : (*g)[key]["summary"];
        return fixed(m["median_deg"].get<double>(), 3) + " / " + fixed(m["p95_deg"].get<double>(), 3);
      };
      const nlohmann::json& sequence = (*g)["model_gaze_sequence"]["summary"];
      std::string slip = "none";
      if (g->contains("slip")) {
        const nlohmann::json& t = (*g)["slip"]["translation_mm"];
        slip = fixed(t[0].get<double>(), 1) + ", " + fixed(t[1].get<double>(), 1) + ", " + fixed(t[2].get<double>(), 1) +
               " mm, yaw " + fixed((*g)["slip"]["yaw_deg"].get<double>(), 1) + "°, pitch " +
               fixed((*g)["slip"]["pitch_deg"].get<double>(), 1) + "°";
      }
      if (g == &e.gaze_user) slip = "a drawn user, calibrated; " + slip;
      robust.push_back({e.side, slip, cell(""), cell("model_gaze"), cell("model_gaze_sequence"),
                        fixed(sequence["eye_center_error_mm"]["p95"].get<double>(), 3),
                        fixed(sequence["pupil_diameter_error_mm"]["median"].get<double>(), 3), cell("model_gaze_pupils")});
    }
  page.table({"eye", "slip", "calibrated LUT: median / p95 °", "model-based gaze, each frame: median / p95 °",
              "model-based gaze, as a recording: median / p95 °", "recording: eye centre error p95 mm",
              "pupil diameter error median mm", "pupils alone, no glints: median / p95 °"},
             robust);
  page.paragraph("The same targets rendered from the built headset as it was calibrated, and after it moved on the "
                 "head; last, a user drawn from the population (docs/calibration.md, \"Users\") after a user "
                 "calibration of 9 fixations, then the slip: the LUT column is the user's table. The LUT holds for the "
                 "eye where calibration found it; the model-based gaze solves the eye's "
                 "pose from the pupil and the glints through the calibrated optics in every frame, and as a "
                 "recording holds the centre at the median of the last frames'; the last column ignores the glints and "
                 "refits the centre from the recording's pupil contours (its first frames keep the calibrated centre; "
                 "docs/gaze.md, \"Pupils alone\").");
  // The user calibration: the drawn user against what the fit found.
  std::vector<std::vector<std::string>> users;
  for (const EyeRun& e : eyes) {
    const nlohmann::json& truth = e.gaze_user["user"];
    const nlohmann::json& err = e.user["error_vs_truth"];
    const nlohmann::json& sd = e.user["sigma"];
    const auto value = [&](const char* key, int digits) {
      return fixed(truth[key].get<double>(), digits) + " (" + fixed(err[key].get<double>(), digits + 1) + ", 1σ " +
             fixed(sd[key].get<double>(), digits + 1) + ")";
    };
    const nlohmann::json& without = e.gaze_user["baseline"]["summary"];
    users.push_back({e.side, value("kappa_horizontal_deg", 2), value("kappa_vertical_deg", 2),
                     value("cornea_anterior_radius_mm", 3), value("apex_distance_mm", 3),
                     fixed(err["eye_center_mm"].get<double>(), 3),
                     fixed(e.user["calibration"]["fixation_rms_deg"].get<double>(), 3),
                     fixed(without["median_deg"].get<double>(), 3) + " / " + fixed(without["p95_deg"].get<double>(), 3)});
  }
  page.table({"eye", "kappa horizontal ° (error, 1σ)", "kappa vertical °", "anterior cornea mm", "apex distance mm",
              "eye centre error mm", "fixations rms after °", "without the user calibration: LUT median / p95 °"},
             users);
  page.paragraph("The drawn user's values, and in brackets the user calibration's error and 1σ (calibrate gaze through "
                 "the calibrated headset; docs/gaze.md, \"User calibration\"). The last column: the calibrated "
                 "headset's table (the model eye's) on the drawn user's slipped frames.");
  for (size_t k = 0; k < eyes.size(); ++k) eye_section(page, eyes[k], reports[k], checks[k]);
  page.heading("Stages");
  std::vector<std::vector<std::string>> times;
  for (const nlohmann::json& t : stages) times.push_back({t["stage"].get<std::string>(), fixed(t["seconds"].get<double>(), 1)});
  times.push_back({"total", fixed(seconds, 1)});
  page.table({"stage", "seconds"}, times);

  core::write_file_atomically((out / "true_vs_recovered.csv").string(), compared_csv(eyes, checks));
  nlohmann::json doc = {{"format", "hmdsim.pipeline/1"}, {"seed", f.seed}, {"stages", stages}, {"seconds", seconds}};
  for (size_t k = 0; k < eyes.size(); ++k) {
    const EyeRun& e = eyes[k];
    nlohmann::json compared = nlohmann::json::array();
    for (const Check& c : checks[k])
      compared.push_back({{"quantity", c.quantity},
                          {"unit", c.unit},
                          {"nominal", std::isnan(c.nominal) ? nlohmann::json(nullptr) : nlohmann::json(c.nominal)},
                          {"truth", c.truth},
                          {"recovered", c.recovered},
                          {"sd", std::isnan(c.sd) ? nlohmann::json(nullptr) : nlohmann::json(c.sd)},
                          {"error", c.error()},
                          {"goal", std::isnan(c.limit()) ? nlohmann::json(nullptr) : nlohmann::json(c.limit())},
                          {"result", c.verdict() == "—" ? nlohmann::json(nullptr) : nlohmann::json(c.verdict() == "pass")}});
    doc["eyes"][e.side] = {{"nominal", core::path_from_file(e.nominal, pipeline_json)},
                           {"truth", core::path_from_file(e.truth, pipeline_json)},
                           {"calibrated", core::path_from_file(e.calibrated, pipeline_json)},
                           {"lut", core::path_from_file((e.dir / "gaze.lut").string(), pipeline_json)},
                           {"deviations", e.deviations},
                           {"gaze", gaze_line(summary(e))},
                           {"gaze_passes", gaze_passes(summary(e))},
                           {"gaze_nominal_lut", gaze_line(baseline(e))},
                           {"robustness",
                            {{"model_gaze", gaze_line(e.gaze["model_gaze"]["summary"])},
                             {"model_gaze_sequence", gaze_line(e.gaze["model_gaze_sequence"]["summary"])},
                             {"slip", e.gaze_slip["slip"]},
                             {"slipped_lut", gaze_line(e.gaze_slip["summary"])},
                             {"slipped_model_gaze", gaze_line(e.gaze_slip["model_gaze"]["summary"])},
                             {"slipped_model_gaze_sequence", gaze_line(e.gaze_slip["model_gaze_sequence"]["summary"])},
                             {"slipped_model_gaze_pupils", e.gaze_slip.contains("model_gaze_pupils")
                                                               ? gaze_line(e.gaze_slip["model_gaze_pupils"]["summary"])
                                                               : nlohmann::json(nullptr)},
                             {"user", e.gaze_user["user"]},
                             {"user_calibration_error", e.user["error_vs_truth"]},
                             {"user_lut", gaze_line(e.gaze_user["summary"])},
                             {"user_without_calibration_lut", gaze_line(e.gaze_user["baseline"]["summary"])},
                             {"user_model_gaze", gaze_line(e.gaze_user["model_gaze"]["summary"])},
                             {"user_model_gaze_sequence", gaze_line(e.gaze_user["model_gaze_sequence"]["summary"])}}},
                           {"display_correction", core::path_from_file(distortion_file(f.output, e.side), pipeline_json)},
                           {"display_correction_residual", e.distortion},
                           {"display_correction_nominal_residual", e.distortion_nominal},
                           {"true_vs_recovered", compared}};
  }
  core::write_file_atomically(pipeline_json, doc.dump(2) + "\n");
  core::write_file_atomically((out / "report.html").string(), page.html());
  return doc;
}

}  // namespace hmd::workflow
