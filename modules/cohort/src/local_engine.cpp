// The local engine: a bounded pool of `brainmatch cohort-task` worker processes.
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <thread>

#include "brainmatch/cohort/cohort.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/progress.h"
#include "engine_support.h"
#include "status_file.h"

namespace brainmatch::cohort {

namespace fs = std::filesystem;

OutputLock::OutputLock(const fs::path& out) {
  fs::create_directories(out / "code");
  const fs::path path = out / "code" / ".lock";
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw InvalidInputError(path.string() + ": cannot create the lock file; check the output folder");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    throw InvalidInputError(
        out.string() +
        ": another brainmatch cohort is running on this folder; wait for it or choose another -o");
  }
}

OutputLock::~OutputLock() {
  if (fd_ >= 0) ::close(fd_);
}

fs::path self_executable() {
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw IoError("cannot find the brainmatch executable (/proc/self/exe): " + ec.message());
  return p;
}

void exec_or_exit(const std::vector<std::string>& args) {
  std::vector<std::string> copy(args);
  std::vector<char*> argv;
  argv.reserve(copy.size() + 1);
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  ::execv(argv[0], argv.data());
  ::_exit(127);
}

std::string clock_text(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char b[32];
  if (s >= 3600)
    std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else
    std::snprintf(b, sizeof b, "%ld:%02ld", s / 60, s % 60);
  return b;
}

void remove_stale_work(const fs::path& out) {
  std::error_code ec;
  fs::remove_all(out / ".work", ec);
}

namespace {

pid_t spawn_task(const fs::path& exe, const Plan& plan, std::size_t index, int threads, bool force) {
  std::vector<std::string> args = {exe.string(),          "cohort-task", plan.out.string(),
                                   std::to_string(index), "--threads",   std::to_string(threads)};
  if (force) args.emplace_back("--force");
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw IoError(std::string("cannot start a worker process: ") + std::strerror(errno));
  if (pid == 0) {
    // A worker dies with the cohort process: a killed run leaves no orphan writing into OUT.
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    exec_or_exit(args);
  }
  return pid;
}

class Progress {
 public:
  explicit Progress(std::size_t total) : total_(total), tty_(::isatty(STDERR_FILENO) != 0) {}

  void finished(const std::string& id, const SubjectStatus& st, int running) {
    ++done_;
    if (st.state != State::kComplete) ++failed_;
    if (tty_) std::fprintf(stderr, "\r\033[K");
    if (st.state == State::kComplete)
      std::fprintf(stderr, "[cohort] %zu/%zu %s complete in %.1f s (peak %.0f MB)", done_, total_, id.c_str(),
                   st.seconds, static_cast<double>(st.peak_rss_bytes) / 1e6);
    else
      std::fprintf(stderr, "[cohort] %zu/%zu %s %s: %s", done_, total_, id.c_str(), state_name(st.state),
                   st.error.c_str());
    std::fprintf(stderr, "; ETA %s\n", eta().c_str());
    draw(running);
  }

  // The bar (terminal only), redrawn in place.
  void draw(int running) {
    if (!tty_) return;
    const int width = 30;
    const int filled = total_ ? static_cast<int>(width * done_ / total_) : width;
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.append(static_cast<std::size_t>(width - filled), '-');
    std::fprintf(stderr, "\r\033[K[cohort] [%s] %zu/%zu done, %zu failed, %d running, elapsed %s, ETA %s",
                 bar.c_str(), done_, total_, failed_, running, clock_text(clock_.seconds()).c_str(),
                 eta().c_str());
    std::fflush(stderr);
  }

  void end() {
    if (tty_) std::fprintf(stderr, "\r\033[K");
  }

 private:
  std::string eta() const {
    if (done_ == 0) return "--";
    return clock_text(clock_.seconds() / static_cast<double>(done_) * static_cast<double>(total_ - done_));
  }
  std::size_t total_, done_ = 0, failed_ = 0;
  bool tty_;
  Stopwatch clock_;
};

}  // namespace

int run_local(const Plan& plan, const LocalOptions& o) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int jobs = o.jobs > 0 ? o.jobs : cores;
  const int threads = o.threads > 0 ? o.threads : std::max(1, cores / jobs);
  const OutputLock lock(plan.out);
  // The plan is written under the lock: a second cohort on this folder is refused before it
  // can replace the plan whose subject indices this run's tasks read.
  write_plan(plan);
  remove_stale_work(plan.out);
  const auto pending = pending_subjects(plan, o.force);
  std::fprintf(
      stderr,
      "[cohort] %zu subjects: %zu already complete (skipped), %zu to run on %d workers x %d threads\n",
      plan.subjects.size(), plan.subjects.size() - pending.size(), pending.size(), jobs, threads);
  const fs::path exe = self_executable();
  Progress progress(pending.size());
  std::map<pid_t, std::size_t> running;
  std::size_t next = 0;
  while (next < pending.size() || !running.empty()) {
    while (next < pending.size() && static_cast<int>(running.size()) < jobs) {
      running[spawn_task(exe, plan, pending[next], threads, o.force)] = pending[next];
      ++next;
    }
    progress.draw(static_cast<int>(running.size()));
    int wstatus = 0;
    const pid_t pid = ::waitpid(-1, &wstatus, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw IoError(std::string("waiting for the workers failed: ") + std::strerror(errno));
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const std::size_t index = it->second;
    running.erase(it);
    const Subject& s = plan.subjects[index];
    if (WIFSIGNALED(wstatus) || (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) > 1)) {
      // The task did not get to write its status: say so in its log, which collect() reads.
      std::ofstream log(plan.out / "logs" / (s.id + ".log"), std::ios::app);
      if (WIFSIGNALED(wstatus))
        log << "brainmatch cohort: the task was killed by signal " << WTERMSIG(wstatus) << "\n";
      else
        log << "brainmatch cohort: the task exited with code " << WEXITSTATUS(wstatus) << "\n";
    }
    progress.finished(s.id, subject_status(plan, index, false), static_cast<int>(running.size()));
  }
  progress.end();
  return report(plan, collect(plan, jobs * threads));
}

}  // namespace brainmatch::cohort
