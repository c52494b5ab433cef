#include "brainmatch/pipeline/compare_pipeline.h"

#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/version.h"
#include "brainmatch/volume/io.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

bool is_segment_folder(const fs::path& p) {
  return fs::is_directory(p) && stored_levels(p) > 0 && fs::exists(p / "graph" / "level-0.json");
}

namespace {

// A segment (or transfer) output folder read back: surfaces, curvature and graphs per level.
SegmentResult load_segment_folder(const fs::path& dir) {
  SegmentResult r;
  r.surface.input = dir;
  const int levels = stored_levels(dir);
  for (int k = 0; k < levels; ++k) {
    StoredLevel s = load_stored_level(dir, k, "give a folder written by `brainmatch segment` or `transfer`");
    hierarchy::HierarchyLevel h;
    h.mesh = std::move(s.mesh);
    r.surface.hierarchy.levels.push_back(std::move(h));
    r.segmentation.levels.push_back(std::move(s.level));
  }
  check_stored_parents(dir, r.segmentation.levels, "give a folder written by `brainmatch segment` or `transfer`");
  return r;
}

}  // namespace

CompareResult run_compare(const fs::path& a, const fs::path& b, const CompareOptions& o) {
  o.segment.validate();
  o.alignment.validate();
  o.match.validate();
  const auto start = std::chrono::steady_clock::now();
  CompareResult r;
  // Folders first: their errors come before the minutes an image's segmentation takes.
  if (is_segment_folder(a)) r.a = load_segment_folder(a);
  if (is_segment_folder(b)) r.b = load_segment_folder(b);
  if (!is_segment_folder(a)) r.a = run_segment(a, o.segment);
  if (!is_segment_folder(b)) r.b = run_segment(b, o.segment);
  if (r.a.segmentation.levels.size() != r.b.segmentation.levels.size())
    throw InvalidInputError(
        b.string() + ": " + std::to_string(r.b.segmentation.levels.size()) + " levels, but " + a.string() +
        " has " + std::to_string(r.a.segmentation.levels.size()) + "; segment both with the same --levels");
  const auto& la = r.a.segmentation.levels.back();
  const auto& lb = r.b.segmentation.levels.back();
  r.alignment = matching::align_surfaces(
      {r.a.surface.hierarchy.levels.back().mesh.vertices, la.curvature.normals},
      {r.b.surface.hierarchy.levels.back().mesh.vertices, lb.curvature.normals}, o.alignment);
  r.levels = matching::match_hierarchy(r.a.segmentation, r.b.segmentation, r.alignment.transform, o.match);
  for (std::size_t k = 0; k < r.levels.size(); ++k) {
    r.similarity.push_back(
        matching::graph_similarity(r.a.segmentation.levels[k], r.b.segmentation.levels[k], r.levels[k]));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

void write_compare_outputs(const fs::path& dir, const CompareResult& r, const std::string& command_line) {
  fs::create_directories(dir / "match");
  std::ostringstream table;
  table << "level\tnodes_a\tnodes_b\tmatched\tfraction_matched\tedges_a\tedges_b\tedges_kept\tmean_residual_"
           "mm\t"
           "edit_distance\n";
  json levels = json::array();
  for (std::size_t k = 0; k < r.levels.size(); ++k) {
    std::ostringstream m;
    m << "a_node\tb_node\tcost\tresidual_mm\ta_x\ta_y\ta_z\tb_x\tb_y\tb_z\n";
    const auto& na = r.a.segmentation.levels[k].nodes;
    const auto& nb = r.b.segmentation.levels[k].nodes;
    for (const auto& x : r.levels[k].matches) {
      const Eigen::Vector3d& ca = na[x.patient - 1].centroid;
      const Eigen::Vector3d& cb = nb[x.atlas - 1].centroid;
      m << x.patient << '\t' << x.atlas << '\t' << x.cost << '\t' << x.residual_mm << '\t' << ca[0] << '\t'
        << ca[1] << '\t' << ca[2] << '\t' << cb[0] << '\t' << cb[1] << '\t' << cb[2] << '\n';
    }
    write_file_atomically(dir / "match" / ("level-" + std::to_string(k) + ".tsv"), m.str());
    const auto& s = r.similarity[k];
    table << k << '\t' << s.nodes_a << '\t' << s.nodes_b << '\t' << s.matched << '\t' << s.fraction_matched
          << '\t' << s.edges_a << '\t' << s.edges_b << '\t' << s.edges_kept << '\t' << s.mean_residual_mm
          << '\t' << s.edit_distance << '\n';
    levels.push_back({{"level", k},
                      {"nodes_a", s.nodes_a},
                      {"nodes_b", s.nodes_b},
                      {"matched", s.matched},
                      {"fraction_matched", s.fraction_matched},
                      {"edges_a", s.edges_a},
                      {"edges_b", s.edges_b},
                      {"edges_kept", s.edges_kept},
                      {"mean_residual_mm", s.mean_residual_mm},
                      {"edit_distance", s.edit_distance}});
  }
  write_file_atomically(dir / "similarity.tsv", table.str());
  const auto matrix = [](const matching::Similarity& t) {
    json rows = json::array();
    const Eigen::Matrix4d m = t.matrix();
    for (int i = 0; i < 4; ++i) rows.push_back({m(i, 0), m(i, 1), m(i, 2), m(i, 3)});
    return rows;
  };
  json starts = json::array();
  for (const auto& s : r.alignment.starts) {
    starts.push_back({{"start_rotation_deg",
                       {s.start_axis_angle_deg[0], s.start_axis_angle_deg[1], s.start_axis_angle_deg[2]}},
                      {"trimmed_rms_mm", s.trimmed_rms_mm},
                      {"score", s.score},
                      {"iterations", s.iterations},
                      {"stopped_early", s.stopped_early},
                      {"matrix", matrix(s.transform)}});
  }
  json j = {{"brainmatch_version", version()},
            {"command_line", command_line},
            {"a", r.a.surface.input.string()},
            {"b", r.b.surface.input.string()},
            {"alignment",
             {{"a_to_b_world_matrix", matrix(r.alignment.transform)},
              {"after_graph_refit_matrix", matrix(r.levels.back().transform)},
              {"chosen_start", r.alignment.chosen},
              {"starts", starts}}},
            {"levels", levels},
            {"seconds", r.seconds}};
  write_file_atomically(dir / "similarity.json", j.dump(2) + "\n");
}

}  // namespace brainmatch::pipeline
