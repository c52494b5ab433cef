// The Slurm engine: an sbatch --array script, one task per pending subject.
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <regex>
#include <sstream>
#include <thread>

#include "brainmatch/cohort/cohort.h"
#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/core/version.h"
#include "engine_support.h"

namespace brainmatch::cohort {

namespace fs = std::filesystem;

namespace {

fs::path find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream ss(path ? path : "");
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (dir.empty()) continue;
    fs::path p = fs::path(dir) / name;
    if (::access(p.c_str(), X_OK) == 0) return p;
  }
  return {};
}

// "0-3,5,7-8" from sorted indices.
std::string array_ranges(const std::vector<std::size_t>& idx) {
  std::string out;
  for (std::size_t i = 0; i < idx.size();) {
    std::size_t j = i;
    while (j + 1 < idx.size() && idx[j + 1] == idx[j] + 1) ++j;
    if (!out.empty()) out += ',';
    out += std::to_string(idx[i]);
    if (j > i) out += "-" + std::to_string(idx[j]);
    i = j + 1;
  }
  return out;
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

void check_no_space(const std::string& what, const std::string& value) {
  if (value.find_first_of(" \t\n") != std::string::npos)
    throw InvalidInputError(what + " '" + value + "' contains white space, which #SBATCH lines cannot carry");
}

// Runs argv, returns its exit code and its stdout.
int run_capture(const std::vector<std::string>& args, std::string* out) {
  int fds[2];
  if (::pipe(fds) != 0) throw IoError(std::string("pipe: ") + std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) throw IoError(std::string("cannot start sbatch: ") + std::strerror(errno));
  if (pid == 0) {
    ::dup2(fds[1], STDOUT_FILENO);
    ::close(fds[0]);
    ::close(fds[1]);
    exec_or_exit(args);
  }
  ::close(fds[1]);
  char buf[4096];
  ssize_t n;
  while ((n = ::read(fds[0], buf, sizeof buf)) != 0) {
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    out->append(buf, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Polls squeue until job `job` has no pending or running task: every 2 s for the first
// minute, then every 10 s, then every 30 s after ten minutes.
void wait_for_job(const std::string& job) {
  const fs::path squeue = find_on_path("squeue");
  if (squeue.empty()) throw InvalidInputError("squeue: not found on PATH; cannot wait for Slurm job " + job);
  const Stopwatch clock;
  std::string last;
  int failures = 0;
  for (;;) {
    const double t = clock.seconds();
    std::this_thread::sleep_for(std::chrono::seconds(t < 60 ? 2 : t < 600 ? 10 : 30));
    std::string text;
    const int code = run_capture({squeue.string(), "-h", "-r", "-j", job, "-o", "%T"}, &text);
    if (code != 0) {
      // The controller may be briefly unreachable, or have forgotten a job that ended.
      if (++failures >= 10) {
        std::fprintf(stderr, "[cohort] squeue failed %d times for job %s; assuming it ended\n", failures,
                     job.c_str());
        return;
      }
      continue;
    }
    failures = 0;
    int pending = 0, running = 0;
    std::istringstream in(text);
    for (std::string state; in >> state;) (state == "PENDING" ? pending : running)++;
    if (pending + running == 0) return;
    const std::string now = std::to_string(pending) + " pending, " + std::to_string(running) + " running";
    if (now != last)
      std::fprintf(stderr, "[cohort] Slurm job %s: %s (%s)\n", job.c_str(), now.c_str(),
                   clock_text(t).c_str());
    last = now;
  }
}

}  // namespace

void check_slurm_available() {
  if (find_on_path("sbatch").empty())
    throw InvalidInputError(
        "sbatch: not found on PATH; run the cohort on a Slurm login node, use --dry-run to only write the "
        "script, "
        "or --engine local");
}

void SlurmOptions::validate() const {
  if (cpus < 1) throw InvalidInputError("--slurm-cpus must be at least 1");
  if (throttle < 0) throw InvalidInputError("--slurm-throttle must be 0 (no limit) or positive");
  for (const auto& [what, v] : {std::pair<std::string, std::string>{"--slurm-partition", partition},
                                {"--slurm-time", time},
                                {"--slurm-mem", mem}})
    check_no_space(what, v);
  // sbatch's time formats: minutes, minutes:seconds, hours:minutes:seconds, days-hours,
  // days-hours:minutes, days-hours:minutes:seconds.
  static const std::regex kTime(R"(\d+(:\d+){0,2}|\d+-\d+(:\d+){0,2})");
  if (!std::regex_match(time, kTime))
    throw InvalidInputError("--slurm-time '" + time + "' is not a Slurm time (e.g. 90, 01:30:00 or 1-12:00:00)");
  static const std::regex kMem(R"(\d+[KMGTkmgt]?)");
  if (!std::regex_match(mem, kMem))
    throw InvalidInputError("--slurm-mem '" + mem + "' is not a Slurm memory size (e.g. 4G or 4000M)");
  for (const auto& a : sbatch_args) {
    check_no_space("--sbatch-arg", a);
    if (a.rfind("-", 0) != 0)
      throw InvalidInputError("--sbatch-arg '" + a + "' is not an sbatch option (e.g. --qos=long)");
  }
}

int run_slurm(const Plan& plan, const SlurmOptions& o) {
  o.validate();
  check_no_space("the output folder", plan.out.string());
  {
    const OutputLock lock(plan.out);  // see run_local
    write_plan(plan);
  }
  const auto pending = pending_subjects(plan, o.force);
  std::fprintf(stderr, "[cohort] %zu subjects: %zu already complete (skipped), %zu to submit\n",
               plan.subjects.size(), plan.subjects.size() - pending.size(), pending.size());
  if (pending.empty()) {
    std::fprintf(stderr, "[cohort] nothing to submit\n");
    return report(plan, collect(plan, 0));
  }
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# Written by brainmatch " << version() << " (brainmatch cohort --engine slurm): one array task per\n"
    << "# subject still to do; the task index is the subject's place in code/cohort.json.\n"
    << "# Resubmitting is safe: a task skips a subject that is already complete.\n"
    << "#SBATCH --job-name=brainmatch-cohort\n"
    << "#SBATCH --array=" << array_ranges(pending) << (o.throttle > 0 ? "%" + std::to_string(o.throttle) : "")
    << "\n"
    << "#SBATCH --output=" << (plan.out / "logs" / "slurm-%A_%a.out").string() << "\n"
    << "#SBATCH --cpus-per-task=" << o.cpus << "\n"
    << "#SBATCH --mem=" << o.mem << "\n"
    << "#SBATCH --time=" << o.time << "\n";
  if (!o.partition.empty()) s << "#SBATCH --partition=" << o.partition << "\n";
  for (const auto& a : o.sbatch_args) s << "#SBATCH " << a << "\n";
  s << "set -eu\n"
    << "exec " << shell_quote(self_executable().string()) << " cohort-task " << shell_quote(plan.out.string())
    << " \"$SLURM_ARRAY_TASK_ID\" --threads \"${SLURM_CPUS_PER_TASK:-1}\"" << (o.force ? " --force" : "")
    << "\n";
  const fs::path script = plan.out / "code" / "cohort.sbatch";
  {
    const OutputLock lock(plan.out);
    remove_stale_work(plan.out);
    write_file_atomically(script, s.str());
  }
  fs::permissions(script, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  if (o.dry_run) {
    std::fprintf(stderr, "[cohort] dry run: wrote %s; submit it with: sbatch %s\n", script.c_str(),
                 script.c_str());
    return 0;
  }
  check_slurm_available();
  // Not `sbatch --wait`: its polling backs off to tens of seconds; squeue is asked instead.
  const std::vector<std::string> args = {find_on_path("sbatch").string(), "--parsable", script.string()};
  std::string stdout_text;
  const int code = run_capture(args, &stdout_text);
  const std::string job = stdout_text.substr(0, stdout_text.find_first_of(";\n"));
  if (job.empty())
    throw InvalidInputError("sbatch refused " + script.string() + " (exit " + std::to_string(code) +
                            "); see its message above (cluster configuration, or the --slurm-* options)");
  std::fprintf(stderr, "[cohort] submitted Slurm job %s (%s)\n", job.c_str(), script.c_str());
  if (!o.wait) {
    std::fprintf(
        stderr,
        "[cohort] Slurm job %s: %zu tasks; follow with `squeue -j %s`; when they end run `brainmatch cohort "
        "--collect %s`\n",
        job.c_str(), pending.size(), job.c_str(), plan.out.c_str());
    std::printf("%s\n", job.c_str());
    return 0;
  }
  wait_for_job(job);
  std::fprintf(stderr, "[cohort] Slurm job %s ended; collecting\n", job.c_str());
  return report(plan, collect(plan, 0));
}

}  // namespace brainmatch::cohort
