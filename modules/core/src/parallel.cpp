#include "brainmatch/core/parallel.h"

#if defined(__linux__)
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

#include <algorithm>
#include <chrono>
#include <limits>

namespace brainmatch {

int worker_count(int threads) {
  if (threads > 0) return threads;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

JobQueue::JobQueue(int background_threads) {
  for (int t = 0; t < background_threads; ++t) threads_.emplace_back([this] { loop(); });
}

JobQueue::~JobQueue() {
  try {
    close();
  } catch (...) {  // reported by close() when the owner calls it; here only joined
  }
}

void JobQueue::submit(int priority, std::function<void()> job) {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    queue_.emplace(std::make_pair(priority, next_++), std::move(job));
  }
  wake_.notify_one();
}

void JobQueue::help_until(const std::shared_future<void>& result, int max_priority) {
  while (result.wait_for(std::chrono::seconds(0)) != std::future_status::ready) {
    std::function<void()> job = take(max_priority);
    if (!job) {
      result.wait();
      return;
    }
    run(job);
  }
}

void JobQueue::close() {
  while (std::function<void()> job = take(std::numeric_limits<int>::max())) run(job);
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  wake_.notify_all();
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

// The first queued job of priority <= max_priority, removed from the queue; empty if none.
std::function<void()> JobQueue::take(int max_priority) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (queue_.empty() || queue_.begin()->first.first > max_priority) return {};
  return pop_first();
}

// The first queued job, removed from the queue (mutex_ held, queue not empty).
std::function<void()> JobQueue::pop_first() {
  std::function<void()> job = std::move(queue_.begin()->second);
  queue_.erase(queue_.begin());
  return job;
}

void JobQueue::run(const std::function<void()>& job) {
  try {
    job();
  } catch (...) {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (!error_) error_ = std::current_exception();
  }
}

void JobQueue::loop() {
  for (;;) {
    std::function<void()> job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return closed_ || !queue_.empty(); });
      if (queue_.empty()) return;
      job = pop_first();
    }
    run(job);
  }
}

void run_jobs(const std::vector<std::function<void()>>& jobs, int threads) {
  const int n = static_cast<int>(jobs.size());
  std::vector<std::exception_ptr> errors(jobs.size());
  {
    // The calling thread is one of the workers (it runs jobs in close()).
    JobQueue queue(std::min(worker_count(threads), n) - 1);
    for (int j = 0; j < n; ++j) {
      queue.submit(0, [&jobs, &errors, j] {
        try {
          jobs[j]();
        } catch (...) {
          errors[j] = std::current_exception();
        }
      });
    }
    queue.close();
  }
  for (const auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
}

void lower_thread_priority() {
#if defined(__linux__)
  // Per thread on Linux (PRIO_PROCESS with a thread id); raising the nice value needs no rights.
  (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19);
#endif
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
