#pragma once
// What the command files share: the image options, list options, the default atlas folder.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "brainmatch/hierarchy/hierarchy.h"
#include "brainmatch/pipeline/surface_pipeline.h"

namespace brainmatch::app {

//! A command as registered on the parser: its subcommand, and what runs when it is chosen.
struct Command {
  CLI::App* cli = nullptr;
  std::function<int()> run;
};

//! Registers `--name` as a comma-separated list of numbers into `out` (empty: not given).
//! A bad item is an InvalidInputError naming the option and `example`.
CLI::Option* add_number_list(CLI::App* cmd, const std::string& name, std::vector<double>* out,
                             const std::string& help, const std::string& example);

//! Registers `--levels` (vertex percentages) into `out`; its default is the hierarchy's.
CLI::Option* add_levels(CLI::App* cmd, std::vector<double>* out);

//! `--levels` percentages into the hierarchy's vertex fractions; empty: keep the default.
void apply_levels(const std::vector<double>& percentages, hierarchy::HierarchyOptions* h);

//! The atlas transfer and cohort use without --atlas: $BRAINMATCH_ATLAS, else the one
//! scripts/setup builds beside the executable.
std::filesystem::path default_atlas_dir();

//! niivue's bundle that the reports copy for their viewer: $BRAINMATCH_NIIVUE, else
//! share/niivue.umd.js beside the executable's folder (the build copies it there from
//! tools/web/node_modules, which scripts/setup installs).
std::filesystem::path default_viewer_script();

//! Writes DIR/qc/report.html (report::write_subject_report with the default viewer) and says
//! where on stderr; a report that cannot be written is a warning, never a failed job.
void write_report(const std::filesystem::path& dir);

//! Runs `write` on a fresh temporary sibling of `out` and then puts it at `out` as a unit
//! (OutputFolder): a failure leaves an earlier `out` as it was. Refused before any work, one
//! line: an empty or unusable `out`, one that is or lies inside an input (or holds one), and
//! an existing folder with files that are not a brainmatch output (it would be replaced).
int write_as_unit(const std::string& out, const std::vector<std::filesystem::path>& inputs,
                  const std::function<void(const std::filesystem::path&)>& write);

// Options shared by every command that reads an image.
struct ImageArgs {
  std::string image;
  std::string out;
  int volume = -1;
  std::string series;
  double max_memory_gb = 8.0;
  double smooth_sigma = 0.0;
  bool no_smooth = false;
  std::string surface = "white";
  int threads = 0;
  std::string skull_strip = "auto";
  std::string brain_mask;
  bool no_bias_correction = false;
  bool force = false;

  void add(CLI::App* cmd);
  pipeline::SurfaceOptions options() const;
  //! The files and folders the command reads (the image, --brain-mask), which -o must not touch.
  std::vector<std::filesystem::path> inputs() const;
};

// One function per command file; `command_line` is recorded in the outputs.
Command add_surface(CLI::App& app, const std::string& command_line);
Command add_segment(CLI::App& app, const std::string& command_line);
Command add_phantom(CLI::App& app);
Command add_brainmask(CLI::App& app, const std::string& command_line);
Command add_isovalue_check(CLI::App& app);
Command add_compare(CLI::App& app, const std::string& command_line);
Command add_atlas_build(CLI::App& app, const std::string& command_line);
Command add_transfer(CLI::App& app, const std::string& command_line);
Command add_cohort(CLI::App& app, const std::string& command_line);
Command add_cohort_task(CLI::App& app);
Command add_report(CLI::App& app);

}  // namespace brainmatch::app
