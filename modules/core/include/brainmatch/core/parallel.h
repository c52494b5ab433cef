#pragma once
//! \file Independent jobs on a few threads, for stages whose outputs must not depend on the
//! thread count: each job writes only its own results, so any schedule gives the same bytes.
#include <functional>
#include <vector>

namespace brainmatch {

//! Worker threads for a `threads` option: 0 means one per core (at least 1).
int worker_count(int threads);

//! Runs every job once on up to worker_count(threads) threads (the calling thread is one of
//! them; jobs are taken in order, so put the longest first). Waits for all of them, then
//! rethrows the exception of the first failed job in job order, if any.
void run_jobs(const std::vector<std::function<void()>>& jobs, int threads);

//! Splits [0, n) into `pieces` contiguous ranges and runs range(begin, end) for each as a
//! job of run_jobs: for loops whose iterations each write only their own results.
void run_ranges(long long n, int pieces, int threads, const std::function<void(long long, long long)>& range);

}  // namespace brainmatch
