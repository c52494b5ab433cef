#pragma once
//! \file Stage timing and progress messages (stderr only).
#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace brainmatch {

//! Wall-clock stopwatch.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  //! Seconds since construction or the last restart.
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void restart() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

//! Records named stage durations in order and prints a progress line per stage to stderr
//! (unless quiet).
class StageTimer {
 public:
  explicit StageTimer(bool quiet = false) : quiet_(quiet) {}
  //! Starts a stage; `announce` prints a start line (for stages long enough to need one;
  //! the input-reading stage stays silent so a bad input gives exactly one error line).
  void begin(const std::string& name, bool announce = true);
  //! Ends the current stage, recording its duration; `detail` is appended to the message.
  void end(const std::string& detail = "");
  //! Keeps the lines of the stages that end from now on until release(): a run refused after
  //! them still prints one line, the error.
  void hold() { holding_ = true; }
  void release();
  const std::vector<std::pair<std::string, double>>& stages() const { return stages_; }
  double total_seconds() const;

 private:
  bool quiet_;
  bool holding_ = false;
  std::string held_;
  std::string current_;
  Stopwatch watch_;
  std::vector<std::pair<std::string, double>> stages_;
};

//! Peak resident set size of this process in bytes (from /proc/self/status), 0 if unknown.
long long peak_rss_bytes();

}  // namespace brainmatch
