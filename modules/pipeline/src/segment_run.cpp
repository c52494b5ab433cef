// The segment job's runs: run_segment() and run_and_write_segment(), which overlaps the
// per-level work (curvature, encoded files, rasterisations) with building the hierarchy.
#include <exception>
#include <future>
#include <memory>
#include <mutex>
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
  r.segmentation = segmentation::segment_hierarchy(r.surface.hierarchy, options.segment,
                                                   std::move(curvatures), options.surface.threads);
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

SegmentResult run_segment(const fs::path& image, const SegmentJobOptions& options, volume::Volume* original,
                          volume::Volume* smoothed,
                          const std::function<void(const SurfaceResult&)>& surface_done) {
  options.validate();
  SegmentResult r;
  SurfaceOptions surface = options.surface;
  surface.pictures = options.pictures;
  r.surface = run_surface(image, surface, smoothed, original);
  if (surface_done) surface_done(r.surface);
  segment_surfaces(r, options);
  return r;
}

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
  // (JobQueue::close), so the map is guarded; each job fills only its own raster slot.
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
  const mesh::GiftiStructure structure = gifti_structure(options.surface.isovalue.surface);
  const std::string subject = options.surface.subject.empty() ? subject_label(image) : options.surface.subject;
  const OutputNames names{dir, file_prefix(subject, image), volume::surface_kind_name(options.surface.isovalue.surface), ""};
  JobQueue background(1);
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
      // Its curvature may still be computed on the main thread (JobQueue::help_until).
      curvature_done[k].get();
      store(names.surface_level(k),
            mesh::encode_gifti(surface_level_gifti(level->mesh, level->fraction, k, image, structure)));
      store(names.ancestor(k), mesh::encode_gifti(ancestor_map_gifti(*level, k, structure)));
      store(names.classes(k), mesh::encode_gifti(classes_gifti(*c, structure)));
      store(names.curvature(k), mesh::encode_gifti(shape_gifti(*c, structure)));
      if (pictures) {
        rasters[k] = rasterise_level(level);
        store(picture_path(dir, k, "classes"), encode_classes_picture(*rasters[k], *c, k, subject));
      }
    });
  };
  SurfaceOptions surface = options.surface;
  surface.pictures = options.pictures;
  r.surface = run_surface(image, surface, nullptr, nullptr, on_level);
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
