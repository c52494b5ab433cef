// `brainmatch compare`: segment two images and match their sulcus graphs coarse to fine.
#include <cstdio>
#include <memory>

#include "brainmatch/pipeline/compare_pipeline.h"
#include "brainmatch/pipeline/surface_pipeline.h"
#include "common.h"

namespace brainmatch::app {

Command add_compare(CLI::App& app, const std::string& command_line) {
  struct Args {
    std::string a, b, out;
    std::vector<double> levels;
  };
  auto a = std::make_shared<Args>();
  auto* cmd =
      app.add_subcommand("compare", "segment two images and match their sulcus graphs coarse to fine");
  cmd->add_option("A", a->a, "first T1 image or segment/transfer output folder (aligned onto B)")->required();
  cmd->add_option("B", a->b, "second T1 image or segment/transfer output folder")->required();
  cmd->add_option("-o,--output", a->out, "output folder")->required();
  add_levels(cmd, &a->levels);
  return {cmd, [a, command_line] {
            pipeline::CompareOptions o;
            o.segment.pictures = false;
            o.segment.surface.quiet = true;
            apply_levels(a->levels, &o.segment.surface.hierarchy);
            pipeline::CompareResult r;
            write_as_unit(a->out, {a->a, a->b}, [&](const std::filesystem::path& dir) {
              r = pipeline::run_compare(a->a, a->b, o);
              pipeline::write_compare_outputs(dir, r, command_line);
            });
            const auto& coarse = r.similarity.back();
            std::fprintf(stderr,
                         "[brainmatch] compare: coarsest level %d/%d sulci, %d matched (%.0f %%), mean "
                         "residual %.2f mm, edit distance %.3f; wrote %s/similarity.tsv, similarity.json "
                         "and match/\n",
                         coarse.nodes_a, coarse.nodes_b, coarse.matched, 100 * coarse.fraction_matched,
                         coarse.mean_residual_mm, coarse.edit_distance, a->out.c_str());
            return 0;
          }};
}

}  // namespace brainmatch::app
