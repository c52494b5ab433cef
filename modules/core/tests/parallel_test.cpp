#include "brainmatch/core/parallel.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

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

TEST(RunJobs, AcceptsNoJobs) { EXPECT_NO_THROW(run_jobs({}, 2)); }

TEST(WorkerCount, ZeroMeansAtLeastOne) {
  EXPECT_GE(worker_count(0), 1);
  EXPECT_EQ(worker_count(3), 3);
}

}  // namespace
}  // namespace brainmatch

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
