#pragma once
//! \file An output folder written as a unit: a job writes into a fresh temporary sibling of
//! its `-o` folder, and only a finished job moves it into place. A failure, an exception,
//! SIGINT or SIGTERM leaves the old folder as it was and no temporary behind.
#include <filesystem>

namespace brainmatch {

class OutputFolder {
 public:
  //! Creates the temporary sibling `.NAME.tmp-PID-N` of `out` (and out's parent folders).
  //! IoError naming `out` when that fails.
  explicit OutputFolder(const std::filesystem::path& out);
  ~OutputFolder();  //!< removes the temporary unless committed
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  //! Where the job writes.
  const std::filesystem::path& path() const { return tmp_; }
  //! Puts the finished folder at `out` in one step: exchanged with an existing `out` (which is
  //! then removed), else renamed. A reader sees the old folder or the new one, never a mix.
  void commit();

 private:
  std::filesystem::path out_, tmp_;
  bool committed_ = false;
  int slot_ = -1;  //!< in the signal handler's list
};

//! Moves the finished folder `tmp` onto `final` as OutputFolder::commit() does (the cohort
//! installs its subjects with it). IoError naming `final` on failure.
void install_folder(const std::filesystem::path& tmp, const std::filesystem::path& final);

}  // namespace brainmatch
