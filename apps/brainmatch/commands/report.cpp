// `brainmatch report DIR`: (re)builds DIR/qc/report.html from an output folder.
#include "brainmatch/report/report.h"

#include <cstdio>
#include <memory>

#include "brainmatch/core/error.h"
#include "common.h"

namespace brainmatch::app {

Command add_report(CLI::App& app) {
  struct Args {
    std::string dir;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "report",
      "(re)build DIR/qc/report.html from an output folder of transfer, segment, surface or a cohort subject");
  cmd->add_option("DIR", a->dir, "the output folder")->required();
  return {cmd, [a] {
            const std::filesystem::path dir = a->dir;
            if (!std::filesystem::is_directory(dir))
              throw InvalidInputError(a->dir + ": not a folder; give an output folder written by brainmatch");
            const auto r = report::write_subject_report(dir, {default_viewer_script()});
            for (const auto& n : r.notes)
              std::fprintf(stderr, "[brainmatch] report: without %s\n", n.c_str());
            std::fprintf(stderr, "[brainmatch] wrote %s (%.1f MB with its data and viewer)\n", r.page.c_str(),
                         static_cast<double>(r.bytes) / 1e6);
            return 0;
          }};
}

}  // namespace brainmatch::app
