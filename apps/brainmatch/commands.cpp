// The command line: registers the commands (one file each under commands/), parses, runs the
// chosen one and turns its errors into one line and an exit code.
#include "commands.h"

#include <cstdio>

#include "brainmatch/core/error.h"
#include "brainmatch/core/version.h"
#include "commands/common.h"

namespace brainmatch::app {

namespace {

std::string joined(const std::vector<std::string>& args) {
  std::string s = "brainmatch";
  for (const auto& a : args) s += " " + a;
  return s;
}

}  // namespace

int run(const std::vector<std::string>& args) {
  CLI::App app{"brainmatch: maps a brain atlas onto a patient's brain through the folds of the cortex"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "brainmatch " + version());
  const std::string command_line = joined(args);
  const std::vector<Command> commands = {add_surface(app, command_line),
                                         add_segment(app, command_line),
                                         add_phantom(app),
                                         add_brainmask(app, command_line),
                                         add_isovalue_check(app),
                                         add_compare(app, command_line),
                                         add_atlas_build(app, command_line),
                                         add_transfer(app, command_line),
                                         add_cohort(app, command_line),
                                         add_cohort_task(app),
                                         add_report(app)};

  std::vector<std::string> reversed(args.rbegin(), args.rend());
  try {
    try {
      app.parse(reversed);  // list options convert their items here and may throw InvalidInputError
    } catch (const CLI::ParseError& e) {
      return app.exit(e);
    }
    for (const auto& c : commands)
      if (*c.cli) return c.run();
  } catch (const InvalidInputError& e) {
    std::fprintf(stderr, "brainmatch: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "brainmatch: error: %s\n", e.what());
    return 1;
  }
  return 1;
}

}  // namespace brainmatch::app
