#pragma once
//! \file The `segment` job: the surface job, then curvature classes, hierarchical sulci and
//! sulcus topology graphs at every level, and their outputs.
#include <filesystem>
#include <functional>
#include <string>

#include "brainmatch/pipeline/surface_pipeline.h"
#include "brainmatch/segmentation/segmentation.h"

namespace brainmatch::pipeline {

//! Every option of the segment job.
struct SegmentJobOptions {
  SurfaceOptions surface;
  segmentation::SegmentOptions segment;
  bool pictures = true;  //!< write qc/level-K-{classes,sulci}.png
  void validate() const;
};

//! What the segment job computed.
struct SegmentResult {
  SurfaceResult surface;
  segmentation::HierarchicalSegmentation segmentation;
  std::vector<std::pair<std::string, double>> stage_seconds;  //!< segment stages only
};

//! Runs the surface job, then segments every level (stage timings on stderr).
//! `original`, when not null, receives the image as read (for jobs that need its intensities;
//! bias-corrected and zero outside the brain when the front end did so), `smoothed` the
//! smoothed image the isosurface was drawn from. `surface_done`, when set, is called on this
//! thread with the surface job's result once it has run, before the segmentation (to start
//! work that needs only the hierarchy beside it; the result is moved out afterwards).
SegmentResult run_segment(const std::filesystem::path& image, const SegmentJobOptions& options,
                          volume::Volume* original = nullptr, volume::Volume* smoothed = nullptr,
                          const std::function<void(const SurfaceResult&)>& surface_done = {});

//! Writes everything write_surface_outputs() writes, plus per level K
//! label/level-K.{classes,sulci,gyri}.label.gii, shape/level-K.curv.shape.gii,
//! graph/level-K.{graphml,json}, graph/hierarchy.json and (with pictures) qc/ PNGs; run.json
//! gains the segment options, counts and timings.
void write_segment_outputs(const std::filesystem::path& dir, const SegmentResult& result,
                           const SegmentJobOptions& options, const std::string& command_line);

//! The segment command: run_segment() then write_segment_outputs(), overlapped. With two or
//! more threads the surf/ files (which depend on the surface hierarchy only) are encoded on a
//! second thread while the segmentation runs; every file is written after the segmentation,
//! the same bytes as the two calls give. Returns what run_segment() returns.
SegmentResult run_and_write_segment(const std::filesystem::path& image, const std::filesystem::path& dir,
                                    const SegmentJobOptions& options, const std::string& command_line);

//! One level as write_segment_outputs() stored it: the surface, its curvature (recomputed
//! from the surface, deterministic) and the sulcus graph's nodes and edges (no per-vertex
//! sulcus labels).
struct StoredLevel {
  mesh::TriangleMesh mesh;
  segmentation::LevelSegmentation level;
};

//! Number of levels stored in DIR (surf/level-K.surf.gii for K = 0, 1, ... present).
int stored_levels(const std::filesystem::path& dir);

//! Reads DIR/surf/level-K.surf.gii and DIR/graph/level-K.json. A missing or malformed file
//! is an InvalidInputError naming it and ending with `remedy` (what the user should do).
StoredLevel load_stored_level(const std::filesystem::path& dir, int k, const std::string& remedy);

//! Checks what ties the stored levels together: every sulcus's parent is a sulcus of the next
//! coarser level (0 at the coarsest). InvalidInputError naming DIR/graph/level-K.json and
//! ending with `remedy` otherwise.
void check_stored_parents(const std::filesystem::path& dir,
                          const std::vector<segmentation::LevelSegmentation>& levels, const std::string& remedy);

}  // namespace brainmatch::pipeline
