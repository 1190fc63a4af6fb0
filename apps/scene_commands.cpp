#include "scene_commands.hpp"

#include <cstdio>
#include <memory>

#include "cli_util.hpp"
#include "hmd/core/error.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/core/output.hpp"
#include "hmd/sim/render_geometry.hpp"
#include "hmd/sim/scene_file.hpp"

namespace hmd::app {
namespace {

struct LabelFlags {
  std::string scene;
  std::vector<std::string> overrides;
  std::string output;
  int points = 64;
  bool json = false;
};

void run_labels(const LabelFlags& f) {
  sim::LabelOptions options;
  options.pupil_points = f.points;
  if (const std::string problem = options.validate(); !problem.empty())
    throw InputError("--points: " + problem);
  const sim::Scene scene = sim::load_scene_file(f.scene, f.overrides);
  const sim::RenderGeometry geometry(scene);
  const sim::Labels labels = sim::compute_labels(scene, options, &geometry);
  const nlohmann::json doc = sim::labels_to_json(scene, labels);
  if (emit_document(doc, f.output, f.json)) return;
  std::printf("%s: labels at %.0f nm%s%s\n", scene.name.c_str(), scene.wavelength_nm,
              f.output.empty() ? "" : " -> ", f.output.c_str());
  if (labels.pupil_ellipse) {
    const auto& e = *labels.pupil_ellipse;
    std::printf("  pupil ellipse   centre (%.3f, %.3f) px, semi-axes %.3f x %.3f px, angle %.2f deg\n",
                e.center.x(), e.center.y(), e.semi_major, e.semi_minor,
                doc["pupil"]["ellipse"]["angle_deg"].get<double>());
  } else {
    std::printf(
        "  pupil ellipse   none: %d of %d edge points have no path to the camera (partly hidden pupil)\n",
        labels.pupil_edge_unsolved, options.pupil_points);
  }
  if (labels.pupil_center_px)
    std::printf("  pupil centre    (%.3f, %.3f) px (the 3D centre seen through the optics)\n",
                labels.pupil_center_px->x(), labels.pupil_center_px->y());
  int visible = 0;
  for (const auto& g : labels.glints) visible += !g.occluded;
  std::printf("  glints          %d of %zu LEDs visible\n", visible, labels.glints.size());
  for (const auto& g : labels.glints)
    if (!g.occluded)
      std::printf("    LED %2d at (%.3f, %.3f) px\n", g.led, g.position_px->x(), g.position_px->y());
}

}  // namespace

void add_scene_commands(CLI::App& app) {
  auto flags = std::make_shared<LabelFlags>();
  CLI::App* labels = app.add_subcommand(
      "labels",
      "Exact labels of a scene: apparent pupil ellipse and glints solved through mirror, lens and cornea");
  labels->add_option("SCENE", flags->scene, "Scene file (hmdsim.scene/1)")->required();
  labels->add_option("--set", flags->overrides, "Override a scene field: key.path=value (repeatable)");
  labels->add_option("-o,--output", flags->output, "Write the label document (JSON) to this file");
  labels->add_option("--points", flags->points, "Pupil-edge points to solve")->capture_default_str();
  labels->add_flag("--json", flags->json, "Print the label document on stdout");
  labels->callback([flags] { run_labels(*flags); });
}

}  // namespace hmd::app
