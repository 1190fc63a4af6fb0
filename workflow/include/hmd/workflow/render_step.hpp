// `hmdsim render` as a typed call: sim::run_render_job, with by default the two pictures a person
// checks a render by, written beside the frame: mask_preview.png (each mask class in its colour,
// sim::mask_class_rgb) and labels.png (the frame with its exact labels drawn, calib::draw_labels).
#pragma once

#include "hmd/sim/render_job.hpp"

namespace hmd::workflow {

struct RenderStepOptions {
  sim::RenderJob job;
  bool preview = true;  ///< mask_preview.png and labels.png
};

/// Renders into job.output_dir (created); throws InputError before any long work on bad options.
sim::RenderOutputs render_step(const sim::Scene& scene, const RenderStepOptions& options,
                               const sim::RenderProgress& progress = {});

}  // namespace hmd::workflow
