#include "brainmatch/core/parallel.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>

namespace brainmatch {

int worker_count(int threads) {
  if (threads > 0) return threads;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

void run_jobs(const std::vector<std::function<void()>>& jobs, int threads) {
  const int n = static_cast<int>(jobs.size());
  std::vector<std::exception_ptr> errors(jobs.size());
  std::atomic<int> next{0};
  auto work = [&] {
    for (int j = next++; j < n; j = next++) {
      try {
        jobs[j]();
      } catch (...) {
        errors[j] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  const int workers = std::min(worker_count(threads), n);
  for (int t = 1; t < workers; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  for (const auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
}

void run_ranges(long long n, int pieces, int threads,
                const std::function<void(long long, long long)>& range) {
  std::vector<std::function<void()>> jobs;
  for (int b = 0; b < pieces; ++b) {
    const long long begin = n * b / pieces, end = n * (b + 1) / pieces;
    if (end > begin) jobs.emplace_back([&range, begin, end] { range(begin, end); });
  }
  run_jobs(jobs, threads);
}

}  // namespace brainmatch
