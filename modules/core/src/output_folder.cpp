// Output folders written as a unit, and their clean-up on SIGINT / SIGTERM.
#include "brainmatch/core/output_folder.h"

#include <dirent.h>
#include <fcntl.h>
#include <linux/fs.h>
#include <sys/stat.h>
#include <signal.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <mutex>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"

namespace brainmatch {

namespace fs = std::filesystem;

namespace {

// The temporaries alive now, as fixed buffers the signal handler can read without allocating.
constexpr int kSlots = 16;
constexpr std::size_t kPathMax = 4096;
std::array<std::array<char, kPathMax>, kSlots> g_paths{};
std::array<std::atomic<bool>, kSlots> g_used{};
std::once_flag g_handlers;

// Removes a folder tree with system calls only (used from the signal handler too).
void remove_tree(const char* path) {
  DIR* d = ::opendir(path);
  if (d != nullptr) {
    while (const dirent* e = ::readdir(d)) {
      if (std::strcmp(e->d_name, ".") == 0 || std::strcmp(e->d_name, "..") == 0) continue;
      std::array<char, kPathMax> child{};
      const int n = std::snprintf(child.data(), child.size(), "%s/%s", path, e->d_name);
      if (n <= 0 || static_cast<std::size_t>(n) >= child.size()) continue;
      struct stat st {};
      if (::lstat(child.data(), &st) == 0 && S_ISDIR(st.st_mode)) {
        remove_tree(child.data());
      } else {
        ::unlink(child.data());
      }
    }
    ::closedir(d);
  }
  ::rmdir(path);
}

extern "C" void on_signal(int sig) {
  for (int i = 0; i < kSlots; ++i)
    if (g_used[i].load()) remove_tree(g_paths[i].data());
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

int register_path(const fs::path& p) {
  std::call_once(g_handlers, [] {
    for (int sig : {SIGINT, SIGTERM}) {
      struct sigaction sa {};
      sa.sa_handler = on_signal;
      sigemptyset(&sa.sa_mask);
      ::sigaction(sig, &sa, nullptr);
    }
  });
  const std::string s = p.string();
  if (s.size() >= kPathMax) return -1;
  for (int i = 0; i < kSlots; ++i) {
    bool expected = false;
    if (g_used[i].load() || !g_used[i].compare_exchange_strong(expected, true)) continue;
    std::memcpy(g_paths[i].data(), s.c_str(), s.size() + 1);
    return i;
  }
  return -1;
}

}  // namespace

void install_folder(const fs::path& tmp, const fs::path& final) {
  std::error_code ec;
  if (final.has_parent_path()) fs::create_directories(final.parent_path(), ec);
  if (fs::exists(final, ec)) {
    if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, final.c_str(), RENAME_EXCHANGE) != 0)
      throw IoError(final.string() + ": cannot replace the previous result (" + std::strerror(errno) + ")");
    fs::remove_all(tmp, ec);  // now the old folder
    return;
  }
  if (std::rename(tmp.c_str(), final.c_str()) != 0)
    throw IoError(final.string() + ": cannot move the result into place (" + std::strerror(errno) + ")");
}

// Removes the temporaries of `target` left by processes that no longer run (killed by SIGKILL,
// or a machine that went down): `.NAME.tmp-PID-N` with no process PID.
void remove_stale_temporaries(const fs::path& target) {
  const std::string prefix = "." + target.filename().string() + ".tmp-";
  std::error_code ec;
  for (fs::directory_iterator it(target.parent_path(), ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string rest = name.substr(prefix.size());
    const std::size_t dash = rest.find('-');
    if (dash == std::string::npos || dash == 0) continue;
    long pid = 0;
    try {
      pid = std::stol(rest.substr(0, dash));
    } catch (const std::exception&) {
      continue;
    }
    if (pid <= 0 || (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)) {
      std::error_code rm;
      fs::remove_all(it->path(), rm);
    }
  }
}

OutputFolder::OutputFolder(const fs::path& out) {
  const fs::path name = out.filename().empty() ? out.parent_path() : out;  // "OUT/" names OUT
  out_ = name.has_parent_path() ? name : fs::path(".") / name;
  remove_stale_temporaries(out_);
  tmp_ = temporary_sibling(out_);
  std::error_code ec;
  fs::create_directories(tmp_, ec);
  if (ec)
    throw IoError(out.string() + ": cannot create the output folder (" + ec.message() + "); choose another -o");
  slot_ = register_path(fs::absolute(tmp_));
}

OutputFolder::~OutputFolder() {
  if (slot_ >= 0) g_used[slot_].store(false);
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
}

void OutputFolder::commit() {
  install_folder(tmp_, out_);
  committed_ = true;
}

}  // namespace brainmatch
