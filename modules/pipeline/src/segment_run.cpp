// The segment job's runs: run_segment() and run_and_write_segment(), which overlaps the
// per-level work (curvature, encoded files, rasterisations) with building the hierarchy.
#include <chrono>
#include <condition_variable>
#include <exception>
#include <functional>
#include <future>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>

#include "brainmatch/core/parallel.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/curvature/curvature.h"
#include "brainmatch/pipeline/segment_pipeline.h"
#include "run_json.h"
#include "segment_outputs.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;

void SegmentJobOptions::validate() const {
  surface.validate();
  segment.validate();
}

namespace {

// The segment stage of a job whose surface stage has run.
// `curvatures`: empty or every level's curvature already computed (see segment_hierarchy).
void segment_surfaces(SegmentResult& r, const SegmentJobOptions& options,
                      std::vector<curvature::Curvature> curvatures = {}) {
  StageTimer timer(options.surface.quiet);
  timer.begin("segment");
  r.segmentation =
      segmentation::segment_hierarchy(r.surface.hierarchy, options.segment, std::move(curvatures));
  std::string counts;
  for (const auto& l : r.segmentation.levels) {
    counts +=
        (counts.empty() ? "" : ", ") + std::to_string(l.nodes.size()) + "/" + std::to_string(l.edges.size());
  }
  timer.end("sulci/edges per level " + counts);
  r.stage_seconds = timer.stages();
  r.surface.peak_rss_bytes = peak_rss_bytes();
}

}  // namespace

SegmentResult run_segment(const fs::path& image, const SegmentJobOptions& options, volume::Volume* original) {
  options.validate();
  SegmentResult r;
  r.surface = run_surface(image, options.surface, nullptr, original);
  segment_surfaces(r, options);
  return r;
}

namespace {

// One background thread that runs submitted jobs, the lowest priority value first, then in
// submission order. The owner's thread helps rather than wait: help_until() runs the queued
// jobs of the most urgent priorities while a result it needs is not ready, and close() runs
// what is left alongside the background thread, then rethrows the first error. Every job
// writes only its own slots, so which thread runs it does not change a byte.
class Background {
 public:
  Background() : thread_([this] { loop(); }) {}
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;
  ~Background() {
    try {
      close();
    } catch (...) {  // reported by close() when the owner calls it; here only joined
    }
  }
  void submit(int priority, std::function<void()> job) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      queue_.emplace(std::make_pair(priority, next_++), std::move(job));
    }
    wake_.notify_one();
  }
  //! Runs queued jobs of priority <= `max_priority` on this thread until `result` is ready;
  //! when none is queued, the job `result` waits for is running on the background thread.
  void help_until(const std::shared_future<void>& result, int max_priority) {
    while (result.wait_for(std::chrono::seconds(0)) != std::future_status::ready) {
      std::function<void()> job = take(max_priority);
      if (!job) {
        result.wait();
        return;
      }
      run(job);
    }
  }
  void close() {
    while (std::function<void()> job = take(std::numeric_limits<int>::max())) run(job);
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    wake_.notify_one();
    if (thread_.joinable()) thread_.join();
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }

 private:
  // The first queued job of priority <= max_priority, removed from the queue; empty if none.
  std::function<void()> take(int max_priority) {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (queue_.empty() || queue_.begin()->first.first > max_priority) return {};
    return pop_first();
  }
  // The first queued job, removed from the queue (mutex_ held, queue not empty).
  std::function<void()> pop_first() {
    std::function<void()> job = std::move(queue_.begin()->second);
    queue_.erase(queue_.begin());
    return job;
  }
  void run(const std::function<void()>& job) {
    try {
      job();  // every job runs, also after an error: a job may own a promise
    } catch (...) {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
    }
  }
  void loop() {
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
  std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::pair<int, long>, std::function<void()>> queue_;
  long next_ = 0;
  bool closed_ = false;
  std::exception_ptr error_;  // under mutex_ while jobs run; read after the join
  std::thread thread_;        // last: starts once the members above exist
};

}  // namespace

SegmentResult run_and_write_segment(const fs::path& image, const fs::path& dir,
                                    const SegmentJobOptions& options, const std::string& command_line) {
  options.validate();
  SegmentResult r;
  if (worker_count(options.surface.threads) < 2) {
    r = run_segment(image, options);
    write_segment_outputs(dir, r, options, command_line);
    return r;
  }
  // A second thread works on each hierarchy level as soon as it is built, while the coarser
  // levels are: its curvature first (the segmentation waits for those), then, encoded into
  // memory (nothing is written before the segmentation is done), its surf/ files, its
  // classes and shape files and its classes picture, whose rasterisation is kept for the
  // sulci picture drawn after the segmentation. Each job reads a copy of its level, so
  // nothing it reads can go away under it, and writes only its own slots.
  const std::size_t levels = options.surface.hierarchy.fractions.size();
  // Filled by the jobs, read after the background is closed. Jobs may run on both threads
  // (Background::close), so the map is guarded; each job fills only its own raster slot.
  EncodedFiles encoded;
  std::mutex encoded_mutex;
  LevelRasters rasters(levels);
  const auto store = [&](fs::path path, std::string bytes) {
    const std::lock_guard<std::mutex> lock(encoded_mutex);
    encoded[std::move(path)] = std::move(bytes);
  };
  std::vector<curvature::Curvature> curvatures(levels);
  std::vector<std::promise<void>> ready(levels);
  std::vector<std::shared_future<void>> curvature_done;
  curvature_done.reserve(levels);
  for (auto& p : ready) curvature_done.push_back(p.get_future().share());
  const bool pictures = options.pictures;
  Background background;
  const auto on_level = [&](std::size_t k, const hierarchy::HierarchyLevel& built) {
    const auto level = std::make_shared<const hierarchy::HierarchyLevel>(built);
    const auto c = std::make_shared<curvature::Curvature>();
    background.submit(0, [&, k, level, c] {
      try {
        *c = curvature::compute_curvature(level->mesh);
        curvatures[k] = *c;
        ready[k].set_value();
      } catch (...) {
        ready[k].set_exception(std::current_exception());
        throw;
      }
    });
    background.submit(1, [&, k, level, c] {
      // Its curvature may still be computed on the main thread (Background::help_until).
      curvature_done[k].get();
      store(surface_level_path(dir, k),
            mesh::encode_gifti(surface_level_gifti(level->mesh, level->fraction, k, image)));
      store(ancestor_map_path(dir, k), mesh::encode_gifti(ancestor_map_gifti(*level, k)));
      store(classes_path(dir, k), mesh::encode_gifti(classes_gifti(*c)));
      store(shape_path(dir, k), mesh::encode_gifti(shape_gifti(*c)));
      if (pictures) {
        rasters[k] = rasterise_level(level);
        store(picture_path(dir, k, "classes"), encode_classes_picture(*rasters[k], *c));
      }
    });
  };
  r.surface = run_surface(image, options.surface, nullptr, nullptr, on_level);
  for (auto& done : curvature_done) {
    background.help_until(done, 0);  // priority 0: the curvatures
    done.get();
  }
  segment_surfaces(r, options, std::move(curvatures));
  background.close();
  write_segment_files(dir, r, options, command_line, &encoded, &rasters);
  return r;
}

}  // namespace brainmatch::pipeline
