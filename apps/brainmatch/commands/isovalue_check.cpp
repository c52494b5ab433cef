// `brainmatch isovalue-check`: PNG slices with the isosurface cross-section, one per isovalue.
#include <cstdio>
#include <memory>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/png.h"
#include "brainmatch/pipeline/surface_pipeline.h"
#include "brainmatch/render/slices.h"
#include "common.h"

namespace brainmatch::app {

namespace fs = std::filesystem;

Command add_isovalue_check(CLI::App& app) {
  struct Args {
    ImageArgs image;
    std::vector<double> iso;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("isovalue-check",
                                 "PNG slices with the isosurface cross-section in red, one per isovalue");
  a->image.add(cmd);
  add_number_list(cmd, "--iso", &a->iso, "comma-separated isovalues (default: the automatic pial and white)",
                  "80,90,100");
  return {cmd, [a] {
            pipeline::SurfaceOptions o = a->image.options();
            o.validate();
            const std::string& out = a->image.out;
            return write_as_unit(out, a->image.inputs(), [&](const std::filesystem::path& dir) {
            const auto job = pipeline::run_brain_mask(a->image.image, o);
            const volume::Volume& original = job.image;
            const volume::Volume smoothed = volume::smooth(original, o.smooth);
            const auto choice = volume::choose_isovalue(original, smoothed, o.isovalue);
            const std::vector<double> values =
                a->iso.empty() ? std::vector<double>{choice.pial, choice.white} : a->iso;
            std::string table = "isovalue\tpicture\tnote\n";
            for (double v : values) {
              char name[64];
              std::snprintf(name, sizeof(name), "iso-%g.png", v);
              write_png(dir / name, render::render_isovalue_check(smoothed, v));
              std::string note;
              if (v == choice.white) note = "automatic white (grey/white)";
              if (v == choice.pial) note = "automatic pial (CSF/grey)";
              table += std::to_string(v) + "\t" + name + "\t" + note + "\n";
              std::fprintf(stderr, "[brainmatch] %s/%s: isovalue %g %s\n", out.c_str(), name, v,
                           note.c_str());
            }
            write_file_atomically(dir / "isovalues.tsv", table);
            });
          }};
}

}  // namespace brainmatch::app
