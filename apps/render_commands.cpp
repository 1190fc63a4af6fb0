#include "render_commands.hpp"

#include <cstdio>
#include <memory>

#include "cli_util.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/sim/mesh.hpp"
#include "hmd/sim/render_job.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/workflow/render_step.hpp"

namespace hmd::app {
namespace {

struct RenderFlags {
  std::string scene;
  std::vector<std::string> overrides;
  std::string output = ".";
  sim::RenderOptions options;
  std::string window;
  bool no_exr = false;
  bool no_preview = false;
  bool json = false;
  bool quiet = false;
};

void run_render(RenderFlags f) {
  if (!f.window.empty()) {
    int x = 0, y = 0, w = 0, h = 0;
    char tail = 0;
    if (std::sscanf(f.window.c_str(), "%d,%d,%d,%d%c", &x, &y, &w, &h, &tail) != 4 || w < 1 || h < 1)
      throw InputError("--window: expected x,y,width,height in pixels (width, height ≥ 1), got " + f.window);
    f.options.window = {x, y, w, h};
  }
  if (const std::string problem = f.options.validate(); !problem.empty()) throw InputError("--" + problem);
  const sim::Scene scene = sim::load_scene_file(f.scene, f.overrides);
  workflow::RenderStepOptions step;
  step.job.output_dir = f.output;
  step.job.options = f.options;
  step.job.write_exr = !f.no_exr;
  step.preview = !f.no_preview;
  core::Progress progress("rendering", "rows", f.quiet);
  const sim::RenderOutputs out =
      workflow::render_step(scene, step, [&](int done, int total) { progress.update(done, total); });
  if (f.json) {
    print_json(out.document);
    return;
  }
  const sim::RenderStats& st = out.render.stats;
  std::printf("%s: %dx%d px, %d spp, seed %llu, %.2f s (iris lighting %.2f s), %.2f Mrays/s\n",
              scene.name.c_str(), out.render.width, out.render.height, f.options.spp,
              static_cast<unsigned long long>(f.options.seed), st.seconds + st.lighting_seconds,
              st.lighting_seconds, 1e-6 * static_cast<double>(st.rays + st.shadow_rays) / st.seconds);
  for (const std::string& file : out.files) std::printf("  wrote %s\n", file.c_str());
}

struct AssetFlags {
  std::string output = "assets/eyelids.gltf";
  sim::EyelidOptions options;
  bool json = false;
};

void run_eyelid_asset(const AssetFlags& f) {
  if (const std::string problem = f.options.validate(); !problem.empty()) throw InputError(problem);
  const std::vector<sim::MorphMesh> meshes{sim::generate_eyelids(f.options), sim::generate_lashes(f.options)};
  sim::write_gltf(meshes, f.output);
  if (f.json) {
    nlohmann::json doc = {{"output", f.output}, {"meshes", nlohmann::json::array()}};
    for (const sim::MorphMesh& m : meshes)
      doc["meshes"].push_back({{"name", m.name}, {"vertices", m.positions.size()}, {"triangles", m.triangles.size()}});
    print_json(doc);
    return;
  }
  for (const sim::MorphMesh& m : meshes)
    std::printf("%s: %zu vertices, %zu triangles, morph targets closed, gaze_up_30\n", m.name.c_str(),
                m.positions.size(), m.triangles.size());
  std::printf("wrote %s\n", f.output.c_str());
}

}  // namespace

void add_render_commands(CLI::App& app) {
  auto assets = std::make_shared<AssetFlags>();
  CLI::App* asset = app.add_subcommand("assets", "Generate the project's glTF assets");
  asset->require_subcommand(1);
  CLI::App* lids = asset->add_subcommand(
      "eyelids",
      "The eyelids and skin round the eye with morph targets closed and gaze_up_30 (docs/rendering.md)");
  lids->add_option("-o,--output", assets->output, "glTF file to write")->capture_default_str();
  lids->add_option("--lid-radius-mm", assets->options.lid_radius, "Sphere the lids lie on")
      ->capture_default_str();
  lids->add_option("--margin-radius-mm", assets->options.margin_radius, "Inner edge of the lid margins")
      ->capture_default_str();
  lids->add_option("--columns", assets->options.columns, "Vertices across")->capture_default_str();
  lids->add_option("--rows", assets->options.rows, "Vertices from each margin outwards")
      ->capture_default_str();
  add_json_flag(lids, assets->json, "the meshes written");
  lids->callback([assets] { run_eyelid_asset(*assets); });

  auto flags = std::make_shared<RenderFlags>();
  CLI::App* render = app.add_subcommand(
      "render",
      "Render the eye camera's image of a scene with its mask and exact labels (docs/rendering.md)");
  render->add_option("SCENE", flags->scene, "Scene file (hmdsim.scene/1)")->required();
  render
      ->add_option("-o,--output", flags->output,
                   "Directory (created) for image.png, radiance.exr, mask.png, labels.json and the previews")
      ->capture_default_str();
  render->add_option("--spp", flags->options.spp, "Samples per pixel")->capture_default_str();
  render->add_option("--seed", flags->options.seed, "Seed of the sampling and the sensor noise")
      ->capture_default_str();
  render->add_option("--threads", flags->options.threads, "Worker threads (0: every core)")
      ->capture_default_str();
  render->add_option("--set", flags->overrides, "Override a scene field: key.path=value (repeatable)");
  render->add_option("--window", flags->window,
                     "Render only this pixel rectangle x,y,width,height inside the image (the rest stays "
                     "black; the mask and labels are still of the whole frame)");
  render->add_flag("--no-exr", flags->no_exr, "Do not write radiance.exr");
  render->add_flag("--no-preview", flags->no_preview,
                   "Do not write mask_preview.png (the mask in colour) and labels.png (the labels drawn)");
  add_json_flag(render, flags->json, "labels.json");
  render->add_flag("-q,--quiet", flags->quiet, "No progress lines on stderr");
  render->callback([flags] { run_render(*flags); });
}

}  // namespace hmd::app
