#pragma once
//! \file The tests' one scratch-folder helper. CTest runs every test case as its own process,
//! two at a time, so a fixed name under the temporary folder is shared by concurrent cases
//! (one case's clean-up removed another's input). The process id makes the name unique among
//! the running cases; within one process the cases run one after another.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace brainmatch::testing {

//! `<tmp>/bm-<pid>-<name>`; nothing is created.
inline std::filesystem::path scratch_path(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("bm-" + std::to_string(::getpid()) + "-" + name);
}

//! A fresh, empty folder `scratch_path(name)` (by default named after the running test case),
//! removed with everything in it when the object goes out of scope.
class ScratchDir {
 public:
  ScratchDir() : ScratchDir(current_test_name()) {}
  explicit ScratchDir(const std::string& name) : path_(scratch_path(name)) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  static std::string current_test_name() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    return info == nullptr ? std::string("scratch")
                           : std::string(info->test_suite_name()) + "-" + info->name();
  }
  std::filesystem::path path_;
};

}  // namespace brainmatch::testing
