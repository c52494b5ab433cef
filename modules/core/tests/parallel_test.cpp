#include "brainmatch/core/parallel.h"

#include <gtest/gtest.h>

#if defined(__linux__)
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

#include <atomic>
#include <cerrno>
#include <chrono>
#include <future>
#include <stdexcept>
#include <string>
#include <thread>

namespace brainmatch {
namespace {

TEST(RunJobs, RunsEveryJobExactlyOnceForAnyThreadCount) {
  for (const int threads : {0, 1, 2, 7}) {
    std::vector<int> runs(50, 0);
    std::vector<std::function<void()>> jobs;
    for (std::size_t j = 0; j < runs.size(); ++j) jobs.emplace_back([&runs, j] { ++runs[j]; });
    run_jobs(jobs, threads);
    for (const int r : runs) EXPECT_EQ(r, 1) << "threads " << threads;
  }
}

TEST(RunJobs, RethrowsTheFirstFailedJobInJobOrderAfterAllRan) {
  for (const int threads : {1, 2}) {
    std::vector<int> runs(6, 0);
    std::vector<std::function<void()>> jobs;
    for (std::size_t j = 0; j < runs.size(); ++j) {
      jobs.emplace_back([&runs, j] {
        ++runs[j];
        if (j == 2 || j == 4) throw std::runtime_error("job " + std::to_string(j));
      });
    }
    try {
      run_jobs(jobs, threads);
      ADD_FAILURE() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "job 2");
    }
    for (const int r : runs) EXPECT_EQ(r, 1);
  }
}

TEST(RunJobs, AllowsNestedCalls) {
  std::vector<std::vector<int>> runs(4, std::vector<int>(5, 0));
  std::vector<std::function<void()>> outer;
  for (auto& inner_runs : runs) {
    outer.emplace_back([&inner_runs] {
      std::vector<std::function<void()>> inner;
      for (auto& r : inner_runs) inner.emplace_back([&r] { ++r; });
      run_jobs(inner, 2);
    });
  }
  run_jobs(outer, 2);
  for (const auto& inner_runs : runs) {
    for (const int r : inner_runs) EXPECT_EQ(r, 1);
  }
}

TEST(RunJobs, ReportsTheFirstJobInJobOrderEvenWhenALaterOneFailsFirst) {
  std::atomic<bool> later_failed{false};
  const std::vector<std::function<void()>> jobs = {
      [&] {
        // Job 1 runs on the other worker; wait (bounded) until it has thrown.
        for (int i = 0; i < 5000 && !later_failed; ++i)
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
        throw std::runtime_error("job 0");
      },
      [&] {
        later_failed = true;
        throw std::runtime_error("job 1");
      }};
  try {
    run_jobs(jobs, 2);
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "job 0");
  }
  EXPECT_TRUE(later_failed);
}

TEST(JobQueue, WithoutBackgroundThreadsRunsByPriorityThenSubmissionOrder) {
  std::vector<int> order;
  JobQueue queue(0);
  for (const auto& [priority, id] :
       std::vector<std::pair<int, int>>{{2, 0}, {1, 1}, {2, 2}, {0, 3}, {1, 4}}) {
    queue.submit(priority, [&order, id = id] { order.push_back(id); });
  }
  EXPECT_TRUE(order.empty());  // nothing runs before the owner helps
  queue.close();
  EXPECT_EQ(order, (std::vector<int>{3, 1, 4, 0, 2}));
}

TEST(JobQueue, HelpUntilRunsOnlyUrgentJobsOnTheOwnersThread) {
  JobQueue queue(0);
  std::promise<void> ready;
  const std::shared_future<void> done = ready.get_future().share();
  std::vector<int> order;
  queue.submit(1, [&order] { order.push_back(1); });
  queue.submit(0, [&order] { order.push_back(0); });
  queue.submit(0, [&order, &ready] {
    order.push_back(2);
    ready.set_value();
  });
  queue.submit(0, [&order] { order.push_back(3); });
  queue.help_until(done, 0);
  EXPECT_EQ(order, (std::vector<int>{0, 2}));  // stops once the result is ready
  queue.close();
  EXPECT_EQ(order, (std::vector<int>{0, 2, 3, 1}));
}

TEST(JobQueue, HelpUntilWaitsForAJobRunningInTheBackground) {
  JobQueue queue(1);
  std::promise<void> ready;
  const std::shared_future<void> done = ready.get_future().share();
  const auto owner = std::this_thread::get_id();
  std::atomic<bool> running{false};
  std::thread::id ran_on;
  queue.submit(0, [&] {
    ran_on = std::this_thread::get_id();
    running = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ready.set_value();
  });
  // Once the background thread has the job nothing is queued: help_until must wait.
  for (int i = 0; i < 5000 && !running; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_TRUE(running);
  queue.help_until(done, 0);
  EXPECT_EQ(done.wait_for(std::chrono::seconds(0)), std::future_status::ready);
  EXPECT_NE(ran_on, owner);
  queue.close();
}

TEST(JobQueue, CloseRunsEveryJobThenRethrowsTheFirstError) {
  for (const int background : {0, 1, 3}) {
    std::vector<std::atomic<int>> runs(20);
    JobQueue queue(background);
    for (std::size_t j = 0; j < runs.size(); ++j) {
      queue.submit(static_cast<int>(j % 3), [&runs, j] {
        ++runs[j];
        if (j == 5) throw std::runtime_error("job 5");
      });
    }
    EXPECT_THROW(
        {
          try {
            queue.close();
          } catch (const std::runtime_error& e) {
            EXPECT_STREQ(e.what(), "job 5");
            throw;
          }
        },
        std::runtime_error);
    for (const auto& r : runs) EXPECT_EQ(r, 1) << "background threads " << background;
    EXPECT_NO_THROW(queue.close());  // reported once
  }
}

TEST(JobQueue, DestructorRunsWhatIsLeftAndDoesNotThrow) {
  int runs = 0;
  {
    JobQueue queue(1);
    queue.submit(0, [&runs] { ++runs; });
    queue.submit(0, [] { throw std::runtime_error("dropped"); });
    queue.submit(1, [&runs] { ++runs; });
  }
  EXPECT_EQ(runs, 2);
}

TEST(JobQueue, JobsMayRunJobsOfTheirOwn) {
  std::vector<int> runs(8, 0);
  JobQueue queue(2);
  for (int half = 0; half < 2; ++half) {
    queue.submit(0, [&runs, half] {
      run_ranges(4, 4, 2, [&runs, half](long long b, long long e) {
        for (long long i = b; i < e; ++i) ++runs[static_cast<std::size_t>(half * 4 + i)];
      });
    });
  }
  queue.close();
  for (const int r : runs) EXPECT_EQ(r, 1);
}

TEST(RunJobs, AcceptsNoJobs) { EXPECT_NO_THROW(run_jobs({}, 2)); }

TEST(WorkerCount, ZeroMeansAtLeastOne) {
  EXPECT_GE(worker_count(0), 1);
  EXPECT_EQ(worker_count(3), 3);
}

TEST(Parallel, RangesCoverEveryIndexOnce) {
  for (const long long n : {0LL, 3LL, 16LL, 1001LL}) {
    for (const int pieces : {1, 7, 16}) {
      std::vector<int> hits(static_cast<std::size_t>(n), 0);
      brainmatch::run_ranges(n, pieces, 2, [&](long long begin, long long end) {
        EXPECT_LT(begin, end);
        for (long long i = begin; i < end; ++i) ++hits[static_cast<std::size_t>(i)];
      });
      for (int h : hits) EXPECT_EQ(h, 1) << "n " << n << " pieces " << pieces;
    }
  }
}

#if defined(__linux__)
// The lowered priority is the calling thread's alone (Linux keeps nice values per thread):
// the thread that asked runs at nice 19, the test's own thread keeps its value.
TEST(LowerThreadPriority, LowersOnlyTheCallingThread) {
  const auto nice_of_this_thread = [] {
    errno = 0;
    return getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
  };
  const int before = nice_of_this_thread();
  int inside = 0;
  std::thread t([&] {
    lower_thread_priority();
    inside = nice_of_this_thread();
  });
  t.join();
  EXPECT_EQ(inside, 19);
  EXPECT_EQ(nice_of_this_thread(), before);
}
#endif

}  // namespace
}  // namespace brainmatch
