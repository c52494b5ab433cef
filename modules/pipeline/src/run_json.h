#pragma once
// Internal to the pipeline module: the pieces of the surface job's outputs that later jobs
// extend.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "brainmatch/mesh/gifti.h"
#include "brainmatch/pipeline/surface_pipeline.h"

namespace brainmatch::pipeline {

//! surf/level-K.surf.gii and surf/level-K.ancestor.func.gii.
void write_surface_levels(const std::filesystem::path& dir, const SurfaceResult& result);
//! The GIFTI of surf/level-K.surf.gii and of surf/level-K.ancestor.func.gii, and their paths.
mesh::GiftiFile surface_level_gifti(const SurfaceResult& result, std::size_t k);
mesh::GiftiFile surface_level_gifti(const mesh::TriangleMesh& mesh, double fraction, std::size_t k,
                                    const std::filesystem::path& input,
                                    const mesh::GiftiStructure& structure);
mesh::GiftiFile ancestor_map_gifti(const SurfaceResult& result, std::size_t k);
mesh::GiftiFile ancestor_map_gifti(const hierarchy::HierarchyLevel& level, std::size_t k,
                                   const mesh::GiftiStructure& structure);
std::filesystem::path surface_level_path(const std::filesystem::path& dir, std::size_t k);
std::filesystem::path ancestor_map_path(const std::filesystem::path& dir, std::size_t k);
//! surf/pial.surf.gii (surf/white.surf.gii when the pial surface drives) and
//! shape/level-0.thickness.shape.gii; nothing when the result has no second surface.
void write_thickness_files(const std::filesystem::path& dir, const SurfaceResult& result);
std::filesystem::path second_surface_path(const std::filesystem::path& dir, const SurfaceResult& result);
std::filesystem::path thickness_path(const std::filesystem::path& dir);
//! surf/level-K.surf.gii of level k.
void write_surface_level(const std::filesystem::path& dir, const SurfaceResult& result, std::size_t k);
//! surf/level-K.ancestor.func.gii of level k.
void write_ancestor_map(const std::filesystem::path& dir, const SurfaceResult& result, std::size_t k);
//! The run.json content of the surface job.
nlohmann::json surface_run_json(const SurfaceResult& result, const SurfaceOptions& options,
                                const std::string& command_line);

}  // namespace brainmatch::pipeline
