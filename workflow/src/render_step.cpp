#include "hmd/workflow/render_step.hpp"

#include <filesystem>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/calib/label_overlay.hpp"
#include "hmd/tracking/overlay.hpp"

namespace hmd::workflow {

sim::RenderOutputs render_step(const sim::Scene& scene, const RenderStepOptions& options,
                               const sim::RenderProgress& progress) {
  sim::RenderJob job = options.job;
  job.mask_preview = options.preview;
  if (options.preview)
    job.more_files = [dir = std::filesystem::path(job.output_dir)](sim::RenderOutputs& out) {
      const std::string png = (dir / "labels.png").string();
      tracking::write_png(png, calib::draw_labels(calib::frame_from_sensor(out.sensor), out.labels));
      out.files.push_back(png);
      out.document["files"]["labels_overlay"] = "labels.png";
    };
  return sim::run_render_job(scene, job, progress);
}

}  // namespace hmd::workflow
