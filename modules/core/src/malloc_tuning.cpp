#include "brainmatch/core/malloc_tuning.h"

#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif
#if defined(__linux__)
#include <unistd.h>
#endif

namespace brainmatch {

namespace {

// Marks the second run.
constexpr const char* kMarker = "BRAINMATCH_MALLOC_TUNED";

bool sanitized() {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  return true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
  return true;
#else
  return false;
#endif
#else
  return false;
#endif
}

// The value of `name` in the environment `env` (null-terminated), or nullptr.
const char* find(char** env, const char* name) {
  const std::size_t n = std::strlen(name);
  for (char** e = env; e != nullptr && *e != nullptr; ++e)
    if (std::strncmp(*e, name, n) == 0 && (*e)[n] == '=') return *e + n + 1;
  return nullptr;
}

// Why the program is not (or would not be) run again with the tunables; nullptr: it would.
const char* why_not(char** env) {
  const char* choice = find(env, "BRAINMATCH_MALLOC_TUNING");
  const char* tunables = find(env, "GLIBC_TUNABLES");
  const char* preload = find(env, "LD_PRELOAD");
  if (choice != nullptr && std::strcmp(choice, "0") == 0) return "BRAINMATCH_MALLOC_TUNING=0";
  if (tunables != nullptr && std::strstr(tunables, "glibc.malloc.") != nullptr)
    return "GLIBC_TUNABLES names glibc.malloc tunables of its own";
  if (preload != nullptr && *preload != '\0') return "LD_PRELOAD is set";
  if (sanitized()) return "a sanitizer build";
#if !defined(__linux__) || !defined(__GLIBC__)
  return "not Linux with glibc";
#else
  return nullptr;
#endif
}

}  // namespace

void exec_with_malloc_tunables(char** argv, char** envp) {
#if defined(__linux__) && defined(__GLIBC__)
  // Called before the libraries' initializers: only the environment given is read, and the
  // new one is built by hand (getenv and setenv may not work yet).
  if (envp == nullptr || argv == nullptr || argv[0] == nullptr) return;
  if (find(envp, kMarker) != nullptr || why_not(envp) != nullptr) return;
  const char* tunables = find(envp, "GLIBC_TUNABLES");
  const std::string value =
      std::string("GLIBC_TUNABLES=") + (tunables != nullptr && *tunables != '\0'
                                            ? std::string(tunables) + ":" + kMallocTunables
                                            : std::string(kMallocTunables));
  std::string marker = std::string(kMarker) + "=1";
  std::vector<char*> env;
  for (char** e = envp; *e != nullptr; ++e)
    if (std::strncmp(*e, "GLIBC_TUNABLES=", 15) != 0) env.push_back(*e);
  env.push_back(const_cast<char*>(value.c_str()));
  env.push_back(marker.data());
  env.push_back(nullptr);
  execve("/proc/self/exe", argv, env.data());
  // Still here: execve failed (no /proc). Go on as we are.
#else
  (void)argv;
  (void)envp;
#endif
}

void tune_malloc() {
#if defined(__GLIBC__)
  // The same values as kMallocTunables, for a run without them; glibc refuses an mmap
  // threshold above 32 MiB.
  mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
  mallopt(M_TOP_PAD, 64 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 256 * 1024 * 1024);
#endif
}

std::string malloc_tuning() {
  if (std::getenv(kMarker) != nullptr) return std::string("glibc.malloc tunables: ") + kMallocTunables;
#if defined(__linux__)
  const char* why = why_not(environ);
#else
  const char* why = why_not(nullptr);
#endif
  return std::string("mallopt only (no huge pages): ") +
         (why != nullptr ? why : "could not run again with GLIBC_TUNABLES (no /proc/self/exe?)");
}

}  // namespace brainmatch
