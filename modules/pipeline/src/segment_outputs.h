#pragma once
// Internal to the pipeline module: the segment job's output files, as the writers and the
// overlapped run (segment_run.cpp) share them.
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "brainmatch/curvature/curvature.h"
#include "brainmatch/hierarchy/hierarchy.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/pipeline/segment_pipeline.h"
#include "brainmatch/render/render.h"
#include "brainmatch/render/text.h"

namespace brainmatch::pipeline {

//! qc/level-K-WHAT.png.
std::filesystem::path picture_path(const std::filesystem::path& dir, std::size_t k, const char* what);

// A level's surface rasterised for its pictures, kept with the level it refers to: the
// classes picture is drawn from it as soon as the level is built, the sulci picture once the
// segmentation is done.
struct LevelRaster {
  std::shared_ptr<const hierarchy::HierarchyLevel> level;
  render::Rasterisation raster;
};
using LevelRasters = std::vector<std::unique_ptr<LevelRaster>>;  // per level; null: none kept

//! A level's rasterisation for its pictures (the views and size the qc pictures use).
std::unique_ptr<LevelRaster> rasterise_level(std::shared_ptr<const hierarchy::HierarchyLevel> level);

// qc/level-K-classes.png, encoded: the Table 1 classes.
std::string encode_classes_picture(const LevelRaster& r, const curvature::Curvature& c, std::size_t k,
                                   const std::string& subject);

//! A picture of render_views(picture_views()) with the view names, orientation markers and a
//! title band (and legend) above: every surface picture of the qc/ folder.
RgbImage framed_views(const RgbImage& views, const std::string& title, const std::string& subtitle,
                      const std::vector<render::LegendEntry>& legend = {});

//! Sulcus or gyrus ids (1..count, 0 none) as a label file: "PREFIX-i" in one colour each.
mesh::GiftiFile region_labels_gifti(const std::vector<int>& region, int count, const std::string& prefix,
                                    const std::string& name, const mesh::GiftiStructure& structure);
// Classes with the Table 1 names and colours.
mesh::GiftiFile classes_gifti(const curvature::Curvature& curvature, const mesh::GiftiStructure& structure);
//! Mean and Gaussian curvature, Kdir . n and the angle deficit, uncompressed, each with its
//! sign convention and a robust display range (add_display_range) in its metadata.
mesh::GiftiFile shape_gifti(const curvature::Curvature& curvature, const mesh::GiftiStructure& structure);

// Already encoded output files (path -> bytes), written as they are.
using EncodedFiles = std::map<std::filesystem::path, std::string>;

//! The files of write_segment_files() but run.json; returns the seconds they took.
double write_segment_data(const std::filesystem::path& dir, const SegmentResult& r, const SegmentJobOptions& o,
                          const EncodedFiles* encoded, const LevelRasters* rasters);
//! What the transfer's outputs need of the patient alone (no label): level 0's depth below
//! its convex hull, and the nearest level-0 vertex of each vertex of the second (pial) surface
//! (empty without one). Computed beside the maps with the patient's files, or by the output
//! writing when they were not (the same values either way).
struct PatientGeometry {
  std::vector<double> level0_depth;
  std::vector<int> second_nearest;
};
PatientGeometry patient_geometry(const SegmentResult& r);

//! run.json of a segment run whose files took `write_seconds` to write.
void write_segment_run_json(const std::filesystem::path& dir, const SegmentResult& r, const SegmentJobOptions& o,
                            const std::string& command_line, double write_seconds);

//! write_segment_outputs(); the files `encoded` (when not null) holds are written as they are,
//! and the sulci pictures are shaded from `rasters` (when not null) where a level has one.
void write_segment_files(const std::filesystem::path& dir, const SegmentResult& r,
                         const SegmentJobOptions& o, const std::string& command_line,
                         const EncodedFiles* encoded, const LevelRasters* rasters);

}  // namespace brainmatch::pipeline
