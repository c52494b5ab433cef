#pragma once
//! \file The allocator's settings for the pipeline's many large, short-lived buffers.
//!
//! Every fresh page costs a fault that the kernel must zero, and on a virtual machine a slow
//! one: a single-atlas transfer of a 1 mm brain took ~110 k minor faults, ~0.8 s of its ~10.4 s
//! of CPU. glibc's malloc keeps that memory and backs it with transparent huge pages when
//! asked: mallopt() sets how much it keeps, but huge pages for malloc (glibc.malloc.hugetlb=1,
//! glibc 2.35 and later) can only be asked for in GLIBC_TUNABLES before the program starts.
#include <string>

namespace brainmatch {

//! The tunables exec_with_malloc_tunables() asks for.
constexpr const char* kMallocTunables =
    "glibc.malloc.hugetlb=1:glibc.malloc.mmap_threshold=33554432:glibc.malloc.top_pad=67108864:"
    "glibc.malloc.trim_threshold=268435456";

//! Runs the program again (execve of /proc/self/exe: the same arguments and PID) with
//! kMallocTunables added to GLIBC_TUNABLES, on Linux with glibc, unless: the environment sets
//! BRAINMATCH_MALLOC_TUNING=0, GLIBC_TUNABLES already names a glibc.malloc tunable (the user's
//! settings win), LD_PRELOAD is set (another allocator, valgrind or heaptrack is in charge),
//! this is a sanitizer build, or this is the second run already (BRAINMATCH_MALLOC_TUNED is
//! set). Returns when it does not (or execve fails). `envp`: the environment, read directly. Called from the
//! executable's .preinit_array, before the shared libraries' initializers, so that the first run costs
//! little. Only the speed changes, never a result.
void exec_with_malloc_tunables(char** argv, char** envp);

//! Sets the same mmap and trim thresholds and top pad with mallopt() (for a run without the
//! tunables); called first in main().
void tune_malloc();

//! How malloc is set up, for run.json: "glibc.malloc tunables: ..." or "mallopt only ...: <why>".
std::string malloc_tuning();

}  // namespace brainmatch
