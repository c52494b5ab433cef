#pragma once
//! \file Scratch paths for tests. CTest runs every test case as its own process, two at a
//! time, so a fixed name under the temporary folder is shared by concurrent cases (one case's
//! clean-up removed another's input). The process id makes the name unique among the running
//! cases; within one process the cases run one after another.
#include <unistd.h>

#include <filesystem>
#include <string>

namespace brainmatch::testing {

//! `<tmp>/bm-<pid>-<name>`; nothing is created.
inline std::filesystem::path scratch_path(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("bm-" + std::to_string(::getpid()) + "-" + name);
}

}  // namespace brainmatch::testing
