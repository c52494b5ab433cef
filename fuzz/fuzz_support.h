#pragma once
// Shared by the libFuzzer targets (see README.md): a private scratch folder on tmpfs, writing the
// input there, and the rule every target enforces: a reader either returns or throws one of
// brainmatch's own errors whose message names the file; any other exception (a raw std::stoi,
// a JSON library type error, std::bad_alloc), a crash, a leak or undefined behaviour is a finding.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

#include "brainmatch/core/error.h"

namespace brainmatch::fuzz {

//! /dev/shm/brainmatch-fuzz-PID (or $TMPDIR when /dev/shm is missing), made once per process and
//! removed at exit (scripts/fuzz removes those of fuzzers that crashed).
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    std::filesystem::path d = base / ("brainmatch-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(scratch(), ec);
    });
    return d;
  }();
  return dir;
}

inline void write_file(const std::filesystem::path& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
}

//! Aborts (a finding) unless `what` names `name`: every error must say which file is wrong.
inline void require_named(const char* what, const std::string& name) {
  if (std::string(what).find(name) == std::string::npos) {
    std::fprintf(stderr, "fuzz: an error that does not name %s: %s\n", name.c_str(), what);
    std::abort();
  }
}

//! Runs `read`; brainmatch's input and I/O errors must name `name`, anything else aborts.
template <class F>
void expect_clean(const std::string& name, F&& read) {
  try {
    read();
  } catch (const InvalidInputError& e) {
    require_named(e.what(), name);
  } catch (const IoError& e) {
    require_named(e.what(), name);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: a raw exception escaped the reader of %s: %s\n", name.c_str(), e.what());
    std::abort();
  }
}

//! Aborts with `message` when `ok` is false: a property of an accepted input that does not hold.
inline void require(bool ok, const char* message) {
  if (!ok) {
    std::fprintf(stderr, "fuzz: accepted input breaks a promise: %s\n", message);
    std::abort();
  }
}

}  // namespace brainmatch::fuzz
