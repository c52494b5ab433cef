// `brainmatch segment`: surface, then curvature classes, hierarchical sulci and sulcus graphs.
#include <cstdio>
#include <memory>

#include "brainmatch/core/error.h"
#include "brainmatch/pipeline/segment_pipeline.h"
#include "common.h"

namespace brainmatch::app {

Command add_segment(CLI::App& app, const std::string& command_line) {
  struct Args {
    ImageArgs image;
    std::vector<double> iso, levels;
    pipeline::SegmentJobOptions job;
    bool no_pictures = false;
  };
  auto a = std::make_shared<Args>();
  auto& s = a->job.segment;
  auto* cmd =
      app.add_subcommand("segment", "surface, then curvature classes, hierarchical sulci and sulcus graphs");
  a->image.add(cmd);
  add_number_list(cmd, "--iso", &a->iso, "isovalue (default: automatic from tissue intensities)",
                  "80,90,100");
  add_levels(cmd, &a->levels);
  cmd->add_option("--graph-steps", s.graph_steps,
                  "contour-growing steps (rings) that may separate two related sulci")
      ->capture_default_str();
  cmd->add_option("--graph-gap-mm", s.graph_gap_mm, "longest geodesic gap between two related sulci, mm")
      ->capture_default_str();
  cmd->add_option("--extension-mm", s.extension_mm,
                  "how far a fine sulcus may reach beyond its parent's footprint, mm")
      ->capture_default_str();
  cmd->add_option("--merge-pass-depth", s.merge_pass_depth_mm,
                  "coarsest level: merge sulci whose contours meet this deep below the convex hull, "
                  "mm (0: off)")
      ->capture_default_str();
  cmd->add_option("--merge-touching", s.merge_touching_mm,
                  "merge coarsest-level sulci whose finest-level sulci touch along a front this long, "
                  "mm (0: off)")
      ->capture_default_str();
  cmd->add_option("--min-sulcus-depth", s.min_sulcus_depth_mm,
                  "coarsest level: drop sulci shallower than this below the convex hull, mm")
      ->capture_default_str();
  cmd->add_option("--min-sulcus-area", s.min_sulcus_area_mm2, "smallest sulcus kept, mm^2")
      ->capture_default_str();
  cmd->add_option("--smoothing-passes", s.smoothing_passes,
                  "area-weighted 1-ring averaging passes of the mean curvature")
      ->capture_default_str();
  cmd->add_option("--majority-passes", s.majority_passes,
                  "then 1-ring majority filter passes on concave/convex")
      ->capture_default_str();
  cmd->add_flag("--no-pictures", a->no_pictures, "do not render qc/ pictures");
  return {cmd, [a, command_line] {
            pipeline::SegmentJobOptions o = a->job;
            o.pictures = !a->no_pictures;
            o.surface = a->image.options();
            if (!a->iso.empty()) {
              if (a->iso.size() != 1)
                throw InvalidInputError("--iso takes one value for the segment command");
              o.surface.isovalue.iso = a->iso[0];
            }
            apply_levels(a->levels, &o.surface.hierarchy);
            o.validate();
            const std::string& out = a->image.out;
            write_as_unit(out, a->image.inputs(), [&](const std::filesystem::path& dir) {
              pipeline::run_and_write_segment(a->image.image, dir, o, command_line);
              write_report(dir);
            });
            std::fprintf(stderr,
                         "[brainmatch] wrote surfaces, labels, curvature, graphs and pictures to %s/ (see "
                         "run.json and qc/report.html)\n",
                         out.c_str());
            return 0;
          }};
}

}  // namespace brainmatch::app
