// One subject of a cohort: `brainmatch cohort-task OUT INDEX`.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>

#include "brainmatch/cohort/cohort.h"
#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/checksum.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/output_folder.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/core/version.h"
#include "brainmatch/pipeline/transfer_pipeline.h"
#include "brainmatch/report/report.h"
#include "status_file.h"
#include "task_options.h"

namespace brainmatch::cohort {

namespace fs = std::filesystem;
using nlohmann::json;

pipeline::TransferOptions transfer_options(const CohortOptions& c, int threads) {
  pipeline::TransferOptions o;
  auto& s = o.segment.surface;
  s.smooth.enabled = c.smooth;
  s.smooth.sigma_mm = c.smooth_sigma_mm;
  s.isovalue.surface = c.surface;
  s.threads = threads;
  s.brainmask.skull_strip = c.skull_strip == "yes"  ? brainmask::SkullStrip::kYes
                            : c.skull_strip == "no" ? brainmask::SkullStrip::kNo
                                                    : brainmask::SkullStrip::kAuto;
  s.brainmask.bias_correction = c.bias_correction;
  s.refuse_unlabelable = true;
  s.force = c.force;
  o.fusion.method = c.fusion == "majority" ? transfer::FusionMethod::kMajority : transfer::FusionMethod::kWeighted;
  if (!c.levels.empty()) {
    s.hierarchy.fractions.clear();
    for (double p : c.levels) s.hierarchy.fractions.push_back(p / 100.0);
  }
  o.segment.pictures = c.pictures;
  o.segment.validate();
  return o;
}

namespace {

// Sends this process's stdout and stderr to `log` (truncated: the log of the last attempt).
void redirect_output(const fs::path& log) {
  fs::create_directories(log.parent_path());
  std::fflush(stdout);
  std::fflush(stderr);
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw IoError(log.string() + ": cannot write the subject's log; check the output folder");
  ::dup2(fd, STDOUT_FILENO);
  ::dup2(fd, STDERR_FILENO);
  ::close(fd);
}

json file_list(const fs::path& dir) {
  std::vector<std::pair<std::string, long long>> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file())
      files.emplace_back(fs::relative(e.path(), dir).generic_string(), static_cast<long long>(e.file_size()));
  std::sort(files.begin(), files.end());
  json out = json::array();
  for (const auto& [p, b] : files) out.push_back({{"path", p}, {"bytes", b}});
  return out;
}

}  // namespace

int run_task(const fs::path& out, std::size_t index, int threads, bool force, const fs::path& viewer_script) {
  const Plan plan = read_plan(out);
  if (index >= plan.subjects.size())
    throw InvalidInputError("cohort-task: index " + std::to_string(index) + " is beyond the " +
                            std::to_string(plan.subjects.size()) + " subjects of " + out.string());
  const Subject& s = plan.subjects[index];
  redirect_output(plan.out / "logs" / (s.id + ".log"));
  const Stopwatch clock;
  std::fprintf(stderr, "[cohort] %s: %s\n", s.id.c_str(), s.input.c_str());
  if (!force && subject_status(plan, index).state == State::kComplete) {
    std::fprintf(stderr, "[cohort] %s: already complete, skipped\n", s.id.c_str());
    return 0;
  }
  char host[256] = "unknown";
  ::gethostname(host, sizeof host - 1);
  const fs::path tmp = plan.out / ".work" / (s.id + "." + host + "." + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp);
  json status = {{"subject", s.id},
                 {"input", s.input.string()},
                 {"options_hash", plan.options_hash},
                 {"brainmatch_version", version()},
                 {"host", host}};
  bool ok = false;
  try {
    const FileDigest d = digest_path(s.input);
    status["input_crc32"] = d.hex();
    status["input_bytes"] = d.bytes;
    auto o = transfer_options(plan.options, threads);
    o.segment.surface.subject = s.id;
    std::vector<pipeline::Atlas> atlases;
    const auto r = pipeline::run_transfer(s.input, plan.options.atlases, o, &atlases, tmp);
    pipeline::write_transfer_outputs(
        tmp, r, atlases, o, "brainmatch cohort-task " + plan.out.string() + " " + std::to_string(index));
    ok = true;
  } catch (const std::exception& e) {
    status["error"] = one_line(e.what());
    std::fprintf(stderr, "brainmatch: error: %s\n", e.what());
    // Nothing half-written: the files written before the failure (the patient's, beside the
    // maps) go; a failed subject holds its status and report.
    fs::remove_all(tmp, ec);
    fs::create_directories(tmp);
  }
  status["status"] = ok ? "complete" : "failed";
  status["seconds"] = clock.seconds();
  status["peak_rss_bytes"] = peak_rss_bytes();
  status["files"] = file_list(tmp);
  write_file_atomically(tmp / kStatusFile, status.dump(2) + "\n");
  // The report reads the status (a failed subject's error goes at its top); it is not in the
  // status's file list: `brainmatch report` rebuilds it from the folder at any time.
  try {
    ::brainmatch::report::write_subject_report(tmp, {viewer_script});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "[cohort] %s: no qc/report.html: %s\n", s.id.c_str(), e.what());
  }
  install_folder(tmp, plan.out / s.folder);
  std::fprintf(stderr, "[cohort] %s: %s in %.1f s, peak %.0f MB\n", s.id.c_str(), ok ? "complete" : "failed",
               clock.seconds(), static_cast<double>(peak_rss_bytes()) / 1e6);
  return ok ? 0 : 1;
}

}  // namespace brainmatch::cohort
