// `brainmatch brainmask`: find the brain (skull-stripping a head), correct the bias, write the mask.
#include <cstdio>
#include <memory>

#include "brainmatch/pipeline/surface_pipeline.h"
#include "common.h"

namespace brainmatch::app {

Command add_brainmask(CLI::App& app, const std::string& command_line) {
  auto a = std::make_shared<ImageArgs>();
  auto* cmd = app.add_subcommand(
      "brainmask", "find the brain (skull-stripping a head), correct the bias field, write the mask");
  a->add(cmd);
  return {cmd, [a, command_line] {
            pipeline::SurfaceOptions o = a->options();
            o.validate();
            pipeline::check_output_folder(a->out);
            const auto r = pipeline::run_brain_mask(a->image, o);
            pipeline::write_brain_mask_job(a->out, r, o, command_line);
            std::fprintf(stderr,
                         "[brainmatch] brainmask: %s, %.0f ml; wrote %s/mask/brainmask.nii.gz, "
                         "mask/brain.nii.gz, qc/brainmask.png and run.json\n",
                         r.brain.decision.c_str(), r.brain.brain_ml, a->out.c_str());
            return 0;
          }};
}

}  // namespace brainmatch::app
