#pragma once
// Each command is a function over its arguments (as in ANTs), so it can run in-process.
#include <string>
#include <vector>

namespace brainmatch::app {

//! Runs the command line `args` (without the program name); returns the exit code.
int run(const std::vector<std::string>& args);

}  // namespace brainmatch::app
