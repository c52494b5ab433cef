#pragma once
//! \file The one scheduler: independent jobs on a few threads, for stages whose outputs must
//! not depend on the thread count: each job writes only its own results, so any schedule
//! gives the same bytes. `JobQueue` runs jobs on background threads while its owner goes on
//! (the owner's thread helps instead of waiting); `run_jobs()` and `run_ranges()` are the
//! blocking form on top of it.
#include <condition_variable>
#include <exception>
#include <functional>
#include <future>
#include <map>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace brainmatch {

//! Worker threads for a `threads` option: 0 means one per core (at least 1).
int worker_count(int threads);

//! Jobs run by `background_threads` threads, the lowest priority value first, then in
//! submission order. The owner's thread helps rather than waits: help_until() runs queued
//! jobs of the most urgent priorities while a result it needs is not ready, and close()
//! runs what is left alongside the background threads, joins them and rethrows the first
//! error (in time). Every job runs, also after another failed (a job may own a promise).
//! With no background thread every job runs on the owner's thread, in close() or
//! help_until(). submit(), help_until() and close() are for the owner's thread only; jobs
//! may use another JobQueue or run_jobs() inside (each has its own threads).
class JobQueue {
 public:
  explicit JobQueue(int background_threads = 1);
  JobQueue(const JobQueue&) = delete;
  JobQueue& operator=(const JobQueue&) = delete;
  //! Closes the queue (runs what is left, joins) but drops the error: call close() to see it.
  ~JobQueue();

  //! Queues `job`; not after close().
  void submit(int priority, std::function<void()> job);
  //! Runs queued jobs of priority <= `max_priority` on this thread until `result` is ready;
  //! when none is queued, the job `result` waits for is running on a background thread.
  void help_until(const std::shared_future<void>& result, int max_priority);
  //! Runs the queued jobs on this thread and the background threads, joins them, then
  //! rethrows the first error of any job, if any. Later calls do nothing.
  void close();

 private:
  std::function<void()> take(int max_priority);
  std::function<void()> pop_first();
  void run(const std::function<void()>& job);
  void loop();

  std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::pair<int, long>, std::function<void()>> queue_;
  long next_ = 0;
  bool closed_ = false;
  std::exception_ptr error_;          // under mutex_ while jobs run; read after the join
  std::vector<std::thread> threads_;  // last: started once the members above exist
};

//! Runs every job once on up to worker_count(threads) threads (the calling thread is one of
//! them; jobs are taken in order, so put the longest first). Waits for all of them, then
//! rethrows the exception of the first failed job in job order, if any. A job may call
//! run_jobs() itself (the inner call has threads of its own).
void run_jobs(const std::vector<std::function<void()>>& jobs, int threads);

//! Lowers the calling thread's scheduling priority (Linux: nice 19 for this thread only, and
//! the threads it starts; elsewhere nothing): for background work whose result is needed
//! late, so that it takes the cores the critical path leaves idle instead of sharing them
//! with it. Only the schedule changes, never a result.
void lower_thread_priority();

//! Splits [0, n) into `pieces` contiguous ranges and runs range(begin, end) for each as a
//! job of run_jobs: for loops whose iterations each write only their own results.
void run_ranges(long long n, int pieces, int threads, const std::function<void(long long, long long)>& range);

}  // namespace brainmatch
