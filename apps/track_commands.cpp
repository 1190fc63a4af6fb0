#include "track_commands.hpp"

#include <cstdio>
#include <memory>
#include <sstream>

#include "cli_util.hpp"
#include "hmd/calib/frame_perturbation.hpp"
#include "hmd/calib/pupil_eval.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/workflow/gaze_job.hpp"
#include "hmd/workflow/track_job.hpp"

namespace hmd::app {
namespace {

struct TrackFlags {
  workflow::TrackJob job;
  std::string list, output, eye_center;
  double min_confidence = -1.0;
  bool json = false;
};

void run_track(TrackFlags f) {
  if (!f.list.empty()) {
    std::istringstream in(core::read_file(f.list));
    for (std::string line; std::getline(in, line);)
      if (!line.empty() && line != "\r") f.job.images.push_back(line.back() == '\r' ? line.substr(0, line.size() - 1) : line);
  }
  if (f.job.images.empty()) throw InputError("track: give frames (IMAGE... or --list FILE)");
  if (f.min_confidence >= 0.0) f.job.min_confidence = f.min_confidence;
  if (!f.eye_center.empty()) f.job.eye_center = parse_vec2(f.eye_center, "--eye-center");
  std::string lines;
  nlohmann::json frames = nlohmann::json::array();
  const std::string method = workflow::track_frames(f.job, [&](const std::string& line) {
    if (f.json)
      frames.push_back(nlohmann::json::parse(line));
    else if (f.output.empty())
      std::printf("%s\n", line.c_str());
    if (!f.output.empty()) lines += line + "\n";
  });
  if (!f.output.empty()) core::write_file_atomically(f.output, lines);
  if (f.json) {
    print_json({{"method", method}, {"output", f.output.empty() ? nlohmann::json(nullptr) : nlohmann::json(f.output)}, {"frames", frames}});
    return;
  }
  if (!f.output.empty())
    std::fprintf(stderr, "tracked %zu frames (%s); wrote %s\n", f.job.images.size(), method.c_str(), f.output.c_str());
}

struct MaskFlags {
  std::string scene;
  std::vector<std::string> overrides;
  std::string from_image;
  std::string output;
  int margin_px = 3;
  bool json = false;
};

void run_lens_mask(const MaskFlags& f) {
  if (f.scene.empty() == f.from_image.empty()) throw InputError("lens-mask: give either SCENE or --from-image IMAGE");
  print_report(workflow::write_lens_mask(f.scene, f.overrides, f.from_image, f.margin_px, f.output), f.json);
}

struct EvalFlags {
  std::string results, labels, table;
  bool json = false;
};

void run_eval(const EvalFlags& f) {
  if (f.labels.empty() == f.table.empty()) throw InputError("eval pupil: give either --labels DIR or --gt TABLE");
  const calib::PupilEvaluation e = f.table.empty()
                                       ? calib::evaluate_pupil_results(f.results, f.labels)
                                       : calib::evaluate_pupil_results_against_table(f.results, f.table);
  if (f.json)
    print_json(calib::to_json(e));
  else
    std::printf("%s", calib::format_evaluation(e).c_str());
}

struct SetFlags {
  std::string scene;
  std::string output;
  calib::EvalSetOptions options;
  bool quiet = false, json = false;
};

void run_eval_set(const SetFlags& f) {
  if (f.options.spp < 1) throw InputError("--spp: must be at least 1, got " + std::to_string(f.options.spp));
  core::Progress progress("eval pupil-set", "frames", f.quiet);
  calib::generate_pupil_eval_set(f.scene, f.output, f.options,
                                 [&](int done, int total) { progress.update(done, total); });
  if (f.json)
    print_json({{"output", f.output}, {"frames", f.options.frames}, {"seed", f.options.seed}, {"plan", f.output + "/plan.json"}});
  else
    std::printf("wrote %d frames, lens_mask.png and plan.json into %s\n", f.options.frames, f.output.c_str());
}

struct PerturbFlags {
  std::string source, output;
  std::uint64_t seed = 1;
  bool quiet = false, json = false;
};

void run_perturb(const PerturbFlags& f) {
  core::Progress progress("eval perturb", "frames", f.quiet);
  calib::perturb_eval_set(f.source, f.output, f.seed, [&](int done, int total) { progress.update(done, total); });
  if (f.json)
    print_json({{"source", f.source}, {"output", f.output}, {"seed", f.seed}, {"perturbation", f.output + "/perturbation.json"}});
  else
    std::printf("wrote the perturbed set and perturbation.json into %s\n", f.output.c_str());
}

}  // namespace

void add_track_commands(CLI::App& app) {
  auto track = std::make_shared<TrackFlags>();
  CLI::App* t =
      app.add_subcommand("track", "Detect the pupil and glints in eye-camera frames (docs/tracking.md)");
  t->add_option("IMAGE", track->job.images, "Frames (PNG, 8 or 16 bit, grey or colour)");
  t->add_option("--list", track->list, "A file of frame paths, one a line (after any IMAGE), in order");
  t->add_option("--lens-mask", track->job.lens_mask,
                "Lens mask M_L (nonzero = lens; hmdsim lens-mask makes one); default: the whole frame for "
                "hybrid, from the first frame for the others");
  t->add_option("--method", track->job.method, "hybrid, stengel, starburst or threshold")->capture_default_str();
  t->add_option("-o,--output", track->output, "JSON-lines file to write (default: stdout)");
  t->add_option("--overlay", track->job.overlay, "Directory (created) for each frame with the result drawn on it");
  t->add_option("--eye-center", track->eye_center,
                "x,y: the image of the eyeball centre (p_E of Alg. 5); default: the lens mask's centroid");
  t->add_option("--headset", track->job.headset,
                "Headset (scene or calibrated headset file): fit pupils by the shape its optics predict "
                "(docs/tracking.md, \"Shape prior\")");
  t->add_option("--set", track->job.overrides, "Override a --headset field: key.path=value (repeatable)");
  t->add_flag("--candidates", track->job.candidates,
              "hybrid: every pupil weighed, with the features of its confidence, in each line");
  t->add_flag("--sequence", track->job.sequence,
              "hybrid: the frames are one recording in order; each starts from the last pupil (faster, steadier)");
  t->add_option("--min-confidence", track->min_confidence,
                "hybrid: the confidence a pupil needs, 0 … 1 (default 0.5); below it the frame is no_pupil");
  t->add_flag("-q,--quiet", track->job.quiet, "No progress lines on stderr");
  t->add_flag("--json", track->json, "Print one JSON document (the method and every frame's result) instead of lines");
  t->callback([track] { run_track(*track); });

  // `hmdsim gaze`: the tracker's pupil and glints through the model-based gaze (docs/gaze.md).
  struct GazeFlags {
    workflow::GazeJob job;
    std::string output;
    bool json = false;
  };
  auto gaze = std::make_shared<GazeFlags>();
  CLI::App* g = app.add_subcommand(
      "gaze", "Per-frame gaze from the pupil and the glints through the headset's optics (docs/gaze.md)");
  g->add_option("IMAGE", gaze->job.images, "Frames of one recording, in order (the headset camera's size)")
      ->required();
  g->add_option("--headset", gaze->job.headset, "The (calibrated) headset the frames were taken with")->required();
  g->add_option("--set", gaze->job.overrides, "Override a --headset field: key.path=value (repeatable)");
  g->add_option("--user", gaze->job.user, "The user's eye (calibrate gaze -o); default: the headset's eye");
  g->add_option("--method", gaze->job.method, "The pupil tracker: hybrid or stengel")->capture_default_str();
  g->add_flag("--frames-alone", gaze->job.frames_alone,
              "Each frame alone (its centre from its own glints), not as one recording");
  g->add_flag("--pupils-only", gaze->job.pupils_only,
              "Glints ignored: the centre refitted from the last --window frames' pupil contours");
  g->add_option("--window", gaze->job.window,
                "A recording's centre: the median of this many frames' glint centres (or, with --pupils-only, "
                "refitted from their pupils)")
      ->capture_default_str();
  g->add_option("-o,--output", gaze->output, "JSON-lines file to write (default: stdout)");
  g->add_flag("-q,--quiet", gaze->job.quiet, "No progress lines on stderr");
  g->add_flag("--json", gaze->json, "Print one JSON document (every frame's line) instead of lines");
  g->callback([gaze] {
    std::string lines;
    nlohmann::json frames = nlohmann::json::array();
    workflow::gaze_frames(gaze->job, [&](const std::string& line) {
      if (gaze->json)
        frames.push_back(nlohmann::json::parse(line));
      else if (gaze->output.empty())
        std::printf("%s\n", line.c_str());
      if (!gaze->output.empty()) lines += line + "\n";
    });
    if (!gaze->output.empty()) core::write_file_atomically(gaze->output, lines);
    if (gaze->json)
      print_json({{"output", gaze->output.empty() ? nlohmann::json(nullptr) : nlohmann::json(gaze->output)},
                  {"frames", frames}});
    else if (!gaze->output.empty())
      std::fprintf(stderr, "solved %zu frames; wrote %s\n", gaze->job.images.size(), gaze->output.c_str());
  });

  auto mask = std::make_shared<MaskFlags>();
  CLI::App* m = app.add_subcommand("lens-mask", "The lens mask M_L from a scene or from a calibration frame");
  m->add_option("SCENE", mask->scene, "Scene file: the pixels that see the eye through the lens");
  m->add_option("--set", mask->overrides, "Override a scene field: key.path=value (repeatable)");
  m->add_option("--from-image", mask->from_image, "A frame with the lens lit, instead of a scene");
  m->add_option("--margin", mask->margin_px, "Erosion of the image-derived mask, px")->capture_default_str();
  m->add_option("-o,--output", mask->output, "PNG to write")->required();
  m->add_flag("--json", mask->json, "Print the mask's size and lens pixels as JSON");
  m->callback([mask] { run_lens_mask(*mask); });

  CLI::App* eval = app.add_subcommand("eval", "Evaluate trackers against rendered labels or a ground-truth table");
  eval->require_subcommand(1);
  auto ev = std::make_shared<EvalFlags>();
  CLI::App* pupil =
      eval->add_subcommand("pupil", "epsilon_Pos, epsilon_Size, detection rates, closed-eye accuracy");
  pupil->add_option("--results", ev->results, "hmdsim track output (JSON lines)")->required();
  pupil->add_option("--labels", ev->labels, "Directory of rendered frames: DIR/<id>/labels.json");
  pupil->add_option("--gt", ev->table,
                    "Ground-truth table image_path,cx,cy,major,minor,angle_deg[,state] (docs/tracking.md)");
  pupil->add_flag("--json", ev->json, "Print the metrics as JSON");
  pupil->callback([ev] { run_eval(*ev); });

  auto set = std::make_shared<SetFlags>();
  CLI::App* s = eval->add_subcommand("pupil-set", "Render the pupil-tracking evaluation set from a scene");
  s->add_option("SCENE", set->scene, "Scene file (the bundled headset: scenes/stengel2015.json)")->required();
  s->add_option("-o,--output", set->output, "Directory to fill (created; existing frames are kept)")
      ->required();
  s->add_option("--frames", set->options.frames, "Frames to render")->capture_default_str();
  s->add_option("--seed", set->options.seed, "Seed of the frame plan")->capture_default_str();
  s->add_option("--spp", set->options.spp, "Samples per pixel")->capture_default_str();
  s->add_option("--threads", set->options.threads, "Worker threads (0: every core)")->capture_default_str();
  s->add_flag("-q,--quiet", set->quiet, "No progress lines on stderr");
  s->add_flag("--json", set->json, "Print what was written as JSON");
  s->callback([set] { run_eval_set(*set); });

  auto perturb = std::make_shared<PerturbFlags>();
  CLI::App* pt = eval->add_subcommand(
      "perturb", "A copy of a rendered evaluation set with real-frame effects in the image (docs/tracking.md)");
  pt->add_option("SET", perturb->source, "Directory made by eval pupil-set")->required();
  pt->add_option("-o,--output", perturb->output, "Directory to write (created)")->required();
  pt->add_option("--seed", perturb->seed, "Seed of the perturbations")->capture_default_str();
  pt->add_flag("-q,--quiet", perturb->quiet, "No progress lines on stderr");
  pt->add_flag("--json", perturb->json, "Print what was written as JSON");
  pt->callback([perturb] { run_perturb(*perturb); });
}

}  // namespace hmd::app
