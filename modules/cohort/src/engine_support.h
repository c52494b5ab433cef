#pragma once
// Shared by the engines.
#include <filesystem>
#include <string>
#include <vector>

namespace brainmatch::cohort {

//! An exclusive flock on OUT/code/.lock for the lifetime of the object; InvalidInputError
//! when another process holds it.
class OutputLock {
 public:
  explicit OutputLock(const std::filesystem::path& out);
  ~OutputLock();
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;

 private:
  int fd_ = -1;
};

std::filesystem::path self_executable();
//! In a forked child: execv(args[0], args); exits with 127 if that fails.
[[noreturn]] void exec_or_exit(const std::vector<std::string>& args);
std::string clock_text(double seconds);  //!< m:ss or h:mm:ss
//! Removes OUT/.work (folders of tasks that were killed); only under the lock.
void remove_stale_work(const std::filesystem::path& out);

}  // namespace brainmatch::cohort
