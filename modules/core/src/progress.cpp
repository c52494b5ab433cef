#include "brainmatch/core/progress.h"

#include <cstdio>
#include <fstream>
#include <sstream>

namespace brainmatch {

void StageTimer::begin(const std::string& name, bool announce) {
  current_ = name;
  watch_.restart();
  if (!quiet_ && announce) std::fprintf(stderr, "[brainmatch] %s ...\n", name.c_str());
}

void StageTimer::end(const std::string& detail) {
  const double s = watch_.seconds();
  stages_.emplace_back(current_, s);
  if (!quiet_) {
    char head[160];
    std::snprintf(head, sizeof head, "[brainmatch] %s done in %.3f s", current_.c_str(), s);
    const std::string line = head + (detail.empty() ? "" : ": " + detail) + "\n";
    if (holding_)
      held_ += line;
    else
      std::fputs(line.c_str(), stderr);
  }
}

void StageTimer::release() {
  holding_ = false;
  std::fputs(held_.c_str(), stderr);
  held_.clear();
}

double StageTimer::total_seconds() const {
  double t = 0;
  for (const auto& s : stages_) t += s.second;
  return t;
}

long long peak_rss_bytes() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) {
      std::istringstream ss(line.substr(6));
      long long kb = 0;
      ss >> kb;
      return kb * 1024;
    }
  }
  return 0;
}

}  // namespace brainmatch
