// The transfer job's outputs: labels/, label/level-0.atlas.label.gii, match/, stats.tsv, the
// qc pictures and transfer.json.
#include <cmath>
#include <map>
#include <sstream>

#include "atlas_files.h"
#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/png.h"
#include "brainmatch/core/version.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/render/render.h"
#include "brainmatch/volume/io.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

void write_transfer_outputs(const fs::path& dir, const TransferResult& r, const Atlas& atlas,
                            const TransferOptions& o, const std::string& command_line) {
  write_segment_outputs(dir, r.patient, o.segment, command_line);
  fs::create_directories(dir / "labels");
  fs::create_directories(dir / "match");
  volume::write_nifti(dir / "labels" / "dseg.nii.gz", r.dseg, label_type(r.dseg));
  write_file_atomically(dir / "labels" / "dseg.tsv", lut_to_tsv(atlas.lut));
  mesh::write_gifti(dir / "label" / "level-0.atlas.label.gii",
                    label_gifti(r.vertex_labels, atlas.lut, "atlas label (transferred)"));
  for (std::size_t k = 0; k < r.levels.size(); ++k) {
    std::ostringstream m;
    m << "patient_node\tatlas_node\tcost\tresidual_mm\n";
    for (const auto& x : r.levels[k].matches)
      m << x.patient << '\t' << x.atlas << '\t' << x.cost << '\t' << x.residual_mm << '\n';
    write_file_atomically(dir / "match" / ("level-" + std::to_string(k) + ".tsv"), m.str());
  }
  // Per label: voxel volume, surface area and area-weighted mean curvature on level 0.
  const auto& c0 = r.patient.segmentation.levels[0].curvature;
  const auto per_label = transfer::label_statistics(r.dseg, r.vertex_labels, c0.area, c0.mean);
  std::ostringstream stats;
  stats << "index\tname\tvolume_mm3\tsurface_area_mm2\tmean_curvature_per_mm\n";
  for (const auto& e : atlas.lut) {
    if (e.index == 0) continue;
    const auto it = per_label.find(e.index);
    const transfer::LabelStatistics l = it == per_label.end() ? transfer::LabelStatistics{} : it->second;
    stats << e.index << '\t' << e.name << '\t' << l.volume_mm3 << '\t' << l.surface_area_mm2 << '\t'
          << (std::isnan(l.mean_curvature_per_mm) ? std::string("n/a") : std::to_string(l.mean_curvature_per_mm))
          << '\n';
  }
  write_file_atomically(dir / "stats.tsv", stats.str());
  if (o.segment.pictures) {
    std::map<int, Rgb> colour;
    for (const auto& e : atlas.lut) colour[e.index] = e.rgb;
    std::vector<Rgb> colours;
    for (int l : r.vertex_labels)
      colours.push_back(l == 0 || !colour.count(l) ? Rgb{200, 200, 200} : colour[l]);
    render::RenderOptions ro;
    ro.width = 640;
    ro.height = 520;
    ro.supersample = 1;
    if (r.label_slices.width > 0) write_png(dir / "qc" / "labels-slices.png", r.label_slices);
    write_png(dir / "qc" / "level-0-atlas-labels.png",
              render::render_views(r.patient.surface.hierarchy.levels[0].mesh, colours,
                                   {render::View::kLeft, render::View::kRight, render::View::kTop}, ro));
  }
  const auto matrix = [](const Eigen::Matrix4d& m) {
    json rows = json::array();
    for (int i = 0; i < 4; ++i) rows.push_back({m(i, 0), m(i, 1), m(i, 2), m(i, 3)});
    return rows;
  };
  json levels = json::array();
  for (std::size_t k = 0; k < r.levels.size(); ++k) {
    const auto& l = r.levels[k];
    double res = 0;
    for (const auto& m : l.matches) res += m.residual_mm;
    levels.push_back(
        {{"level", k},
         {"matched", l.matches.size()},
         {"unmatched_patient", l.unmatched_patient},
         {"unmatched_atlas", l.unmatched_atlas},
         {"mean_residual_mm", l.matches.empty() ? 0.0 : res / static_cast<double>(l.matches.size())}});
  }
  json times = json::object();
  for (const auto& [name, s] : r.stage_seconds) times[name] = s;
  double runner_up = 0;  // the best score of the other starts
  for (std::size_t k = 0; k < r.alignment.starts.size(); ++k)
    if (static_cast<int>(k) != r.alignment.chosen) runner_up = std::max(runner_up, r.alignment.starts[k].score);
  json j = {{"brainmatch_version", version()},
            {"command_line", command_line},
            {"atlas", fs::absolute(atlas.dir).string()},
            {"alignment",
             {{"patient_to_atlas_matrix", matrix(r.alignment.transform.matrix())},
              {"chosen_start", r.alignment.chosen},
              {"score", r.alignment.starts[r.alignment.chosen].score},
              {"dense_level_agreement", r.alignment_agreement},
              {"runner_up_score", runner_up},
              {"trimmed_rms_mm", r.alignment.starts[r.alignment.chosen].trimmed_rms_mm},
              {"scale", r.alignment.transform.scale}}},
            {"levels", levels},
            {"ribbon_mm", o.paint.ribbon_mm},
            {"ribbon_painting", r.gated ? "gated by the atlas label extent (atlas ribbon coverage < 0.5)"
                                        : "whole ribbon (atlas ribbon coverage >= 0.5)"},
            {"deformation",
             {{"nodes", r.map.nodes().size()},
              {"largest_node_translation_mm", r.map.largest_displacement()},
              {"reverse_pair_weight", o.deformation.reverse_weight},
              {"sulcus_consistent_pairs", o.sulcus_pairs},
              {"function_tolerance", o.deformation.function_tolerance}}},
            {"volume_labels_through_the_map", atlas.volume_labels},
            {"surface_vote_neighbours", r.gated ? o.surface.neighbours : o.surface.parcellation_neighbours},
            {"surface_label_smoothing_passes", o.surface.smoothing_passes},
            {"timings_seconds", times}};
  write_file_atomically(dir / "transfer.json", j.dump(2) + "\n");
}

}  // namespace brainmatch::pipeline