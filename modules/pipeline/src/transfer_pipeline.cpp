#include "brainmatch/pipeline/transfer_pipeline.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <future>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/checksum.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/core/png.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/curvature/curvature.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/render/render.h"
#include "brainmatch/volume/io.h"
#include "brainmatch/volume/slice_check.h"
#include "gifti_arrays.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string read_text(const fs::path& p, const std::string& what) {
  std::ifstream in(p, std::ios::binary);
  if (!in)
    throw InvalidInputError(p.string() + ": " + what +
                            " is missing; rebuild it with `brainmatch atlas build`");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

json file_digest(const fs::path& p) {
  const FileDigest d = digest_path(p);
  return {{"path", fs::absolute(p).string()}, {"bytes", d.bytes}, {"crc32", d.hex()}};
}

std::string hex_colour(const std::array<std::uint8_t, 3>& c) {
  char s[8];
  std::snprintf(s, sizeof s, "#%02x%02x%02x", c[0], c[1], c[2]);
  return s;
}

bool same_grid(const volume::VolumeGeometry& a, const volume::VolumeGeometry& b) {
  return a.size == b.size && (a.voxel_to_ras - b.voxel_to_ras).cwiseAbs().maxCoeff() < 1e-3;
}

mesh::GiftiFile label_gifti(const std::vector<int>& labels, const std::vector<LutEntry>& lut,
                            const std::string& name) {
  mesh::GiftiFile f;
  f.metadata["generated_by"] = "brainmatch " + version();
  f.labels.push_back({0, "unknown", {0, 0, 0, 0}});
  for (const auto& e : lut) {
    if (e.index == 0) continue;
    f.labels.push_back({e.index, e.name, {e.rgb[0] / 255.0f, e.rgb[1] / 255.0f, e.rgb[2] / 255.0f, 1.0f}});
  }
  f.arrays.push_back(int_array(labels, "NIFTI_INTENT_LABEL", name));
  return f;
}

volume::NiftiType label_type(const volume::Volume& v) {
  float hi = 0, lo = 0;
  for (float x : v.voxels) {
    hi = std::max(hi, x);
    lo = std::min(lo, x);
  }
  return hi <= 32767 && lo >= -32768 ? volume::NiftiType::kInt16 : volume::NiftiType::kInt32;
}

}  // namespace

std::vector<LutEntry> read_lut(const fs::path& path) {
  std::istringstream in(read_text(path, "the look-up table"));
  std::vector<LutEntry> out;
  std::string line;
  bool tsv = false;
  int index_col = 0, name_col = 1, colour_col = -1, row = 0;
  std::set<int> seen;
  while (std::getline(in, line)) {
    ++row;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cols;
    if (line.find('\t') != std::string::npos) {
      std::stringstream s(line);
      for (std::string c; std::getline(s, c, '\t');) cols.push_back(c);
    } else {
      std::stringstream s(line);
      for (std::string c; s >> c;) cols.push_back(c);
    }
    if (row == 1 && !cols.empty() && cols[0] == "index") {
      tsv = true;
      for (std::size_t i = 0; i < cols.size(); ++i) {
        if (cols[i] == "index") index_col = static_cast<int>(i);
        if (cols[i] == "name") name_col = static_cast<int>(i);
        if (cols[i] == "color") colour_col = static_cast<int>(i);
      }
      continue;
    }
    if (static_cast<int>(cols.size()) <= std::max(index_col, name_col)) {
      throw InvalidInputError(path.string() + ": line " + std::to_string(row) +
                              " lacks an index or a name; expected `index<TAB>name[<TAB>color]`");
    }
    LutEntry e;
    try {
      std::size_t used = 0;
      e.index = std::stoi(cols[index_col], &used);
      if (used != cols[index_col].size()) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      throw InvalidInputError(path.string() + ": line " + std::to_string(row) + ": index '" +
                              cols[index_col] + "' is not an integer");
    }
    e.name = cols[name_col];
    const auto c = render::label_colour(e.index);
    e.rgb = {c.r, c.g, c.b};
    if (tsv && colour_col >= 0 && colour_col < static_cast<int>(cols.size()) &&
        cols[colour_col].size() == 7 && cols[colour_col][0] == '#') {
      const unsigned long v = std::stoul(cols[colour_col].substr(1), nullptr, 16);
      e.rgb = {static_cast<std::uint8_t>(v >> 16), static_cast<std::uint8_t>(v >> 8),
               static_cast<std::uint8_t>(v)};
    }
    if (!seen.insert(e.index).second)
      throw InvalidInputError(path.string() + ": index " + std::to_string(e.index) + " appears twice");
    out.push_back(e);
  }
  if (out.empty()) throw InvalidInputError(path.string() + ": the look-up table has no entries");
  return out;
}

std::string lut_to_tsv(const std::vector<LutEntry>& lut) {
  std::ostringstream s;
  s << "index\tname\tcolor\n";
  for (const auto& e : lut) s << e.index << '\t' << e.name << '\t' << hex_colour(e.rgb) << '\n';
  return s.str();
}

void build_atlas(const fs::path& t1, const fs::path& labels_path, const fs::path& lut_path,
                 const fs::path& out, const AtlasBuildOptions& o, const std::string& command_line) {
  o.segment.validate();
  check_output_folder(out);
  const auto lut = read_lut(lut_path);
  const volume::Volume labels = volume::read_volume(labels_path);
  // Both read before any work, so that a label map on another grid fails at once.
  const volume::Volume image = volume::read_volume(t1, o.segment.surface.read);
  if (!same_grid(labels.geometry, image.geometry)) {
    throw InvalidInputError(
        labels_path.string() +
        ": the label map's grid (size or voxel-to-world matrix) differs from the atlas T1's; "
        "resample it onto the T1 grid first");
  }
  std::set<int> known;
  for (const auto& e : lut) known.insert(e.index);
  for (int l : o.volume_labels) {
    if (!known.count(l))
      throw InvalidInputError(lut_path.string() + ": volume label " + std::to_string(l) +
                              " has no entry; list only labels of the LUT");
  }
  const SegmentResult seg = run_segment(t1, o.segment);
  write_segment_outputs(out, seg, o.segment, command_line);
  const auto& m0 = seg.surface.hierarchy.levels[0].mesh;
  const auto vertex_labels =
      transfer::sample_vertex_labels(m0, seg.segmentation.levels[0].curvature.normals, labels, o.sampling);
  transfer::PaintOptions ribbon;
  // Coverage is measured on the core of the ribbon (4 mm of the white surface), whatever
  // width transfer paints: it only tells a whole-cortex parcellation from a partial atlas.
  ribbon.ribbon_mm = 4.0;
  ribbon.ribbon_low = 0.5 * seg.surface.isovalue.pial;
  ribbon.ribbon_high = seg.surface.isovalue.white;
  const double coverage = transfer::ribbon_coverage(image, m0, labels, ribbon);
  volume::write_nifti(out / "labels.nii.gz", labels, label_type(labels));
  write_file_atomically(out / "lut.tsv", lut_to_tsv(lut));
  mesh::write_gifti(out / "label" / "level-0.atlas.label.gii",
                    label_gifti(vertex_labels, lut, "atlas label (sampled across the ribbon)"));
  int unknown = 0;
  for (float v : labels.voxels) unknown += v != 0 && !known.count(static_cast<int>(std::lround(v))) ? 1 : 0;
  json manifest = {
      {"format", "brainmatch-atlas"},
      {"format_version", kAtlasFormatVersion},
      {"brainmatch_version", version()},
      {"command_line", command_line},
      {"levels", seg.surface.hierarchy.levels.size()},
      {"inputs",
       {{"t1", file_digest(t1)}, {"labels", file_digest(labels_path)}, {"lut", file_digest(lut_path)}}},
      {"options",
       {{"level_fractions", o.segment.surface.hierarchy.fractions},
        {"ribbon_sampling_mm", {o.sampling.inner_mm, o.sampling.outer_mm, o.sampling.step_mm}},
        {"min_sulcus_area_mm2", o.segment.segment.min_sulcus_area_mm2},
        {"graph_steps", o.segment.segment.graph_steps},
        {"graph_gap_mm", o.segment.segment.graph_gap_mm},
        {"merge_touching_mm", o.segment.segment.merge_touching_mm},
        {"min_sulcus_depth_mm", o.segment.segment.min_sulcus_depth_mm}}},
      {"label_voxels_without_lut_entry", unknown},
      {"ribbon_coverage", coverage},
      {"volume_labels", std::set<int>(o.volume_labels.begin(), o.volume_labels.end())}};
  // The manifest is written last: an atlas folder without one is incomplete.
  write_file_atomically(out / "manifest.json", manifest.dump(2) + "\n");
}

namespace {

// The manifest of an atlas folder, checked for the format and version.
json read_atlas_manifest(const fs::path& dir) {
  const fs::path mpath = dir / "manifest.json";
  json manifest;
  try {
    manifest = json::parse(read_text(mpath, "the atlas manifest"));
  } catch (const json::exception&) {
    throw InvalidInputError(mpath.string() +
                            ": not valid JSON; rebuild the atlas with `brainmatch atlas build`");
  }
  if (manifest.value("format", "") != "brainmatch-atlas" ||
      manifest.value("format_version", -1) != kAtlasFormatVersion) {
    throw InvalidInputError(mpath.string() + ": atlas format version " +
                            std::to_string(manifest.value("format_version", -1)) +
                            ", this brainmatch reads version " + std::to_string(kAtlasFormatVersion) +
                            "; rebuild the atlas with `brainmatch atlas build`");
  }
  return manifest;
}

}  // namespace

Atlas load_atlas(const fs::path& dir) {
  Atlas a;
  a.dir = dir;
  const json manifest = read_atlas_manifest(dir);
  const int levels = manifest.value("levels", 0);
  a.ribbon_coverage = manifest.value("ribbon_coverage", 1.0);
  try {
    if (manifest.contains("volume_labels"))
      a.volume_labels = manifest.at("volume_labels").get<std::set<int>>();
  } catch (const json::exception&) {
    throw InvalidInputError((dir / "manifest.json").string() +
                            ": volume_labels is not a list of integers; rebuild the atlas");
  }
  a.segmentation.levels.resize(static_cast<std::size_t>(levels));
  for (int k = 0; k < levels; ++k) {
    StoredLevel stored = load_stored_level(dir, k, "rebuild the atlas with `brainmatch atlas build`");
    a.meshes.push_back(std::move(stored.mesh));
    a.segmentation.levels[k] = std::move(stored.level);
  }
  const fs::path vl = dir / "label" / "level-0.atlas.label.gii";
  if (!fs::exists(vl)) throw InvalidInputError(vl.string() + ": missing from the atlas; rebuild it");
  const auto vf = mesh::read_gifti(vl);
  if (vf.arrays.empty() || vf.arrays[0].is_float || vf.arrays[0].ints.size() != a.meshes[0].vertices.size())
    throw InvalidInputError(vl.string() +
                            ": does not hold one integer label per level-0 vertex; rebuild the atlas");
  a.vertex_labels.assign(vf.arrays[0].ints.begin(), vf.arrays[0].ints.end());
  const fs::path lv = dir / "labels.nii.gz";
  if (!fs::exists(lv)) throw InvalidInputError(lv.string() + ": missing from the atlas; rebuild it");
  a.labels = volume::read_volume(lv);
  a.lut = read_lut(dir / "lut.tsv");
  return a;
}

namespace {

// Everything after the patient's segmentation: alignment, matching, map and labels.
void match_and_transfer(const fs::path& patient, const volume::Volume& t1, const Atlas& atlas,
                        const TransferOptions& o, TransferResult* result) {
  TransferResult& r = *result;
  const auto& ps = r.patient.segmentation;
  const int levels = static_cast<int>(ps.levels.size());
  if (levels != static_cast<int>(atlas.segmentation.levels.size())) {
    throw InvalidInputError(atlas.dir.string() + ": the atlas has " +
                            std::to_string(atlas.segmentation.levels.size()) + " levels, the patient " +
                            std::to_string(levels) + "; use the same --levels as the atlas build");
  }
  // A patient that is not a brain (a sphere, noise) has almost no folds to match.
  const std::size_t coarse_sulci = ps.levels.back().nodes.size();
  const std::size_t atlas_sulci = atlas.segmentation.levels.back().nodes.size();
  if (coarse_sulci < std::max<std::size_t>(3, atlas_sulci / 5)) {
    throw InvalidInputError(patient.string() + ": only " + std::to_string(coarse_sulci) +
                            " sulci at the coarsest level against the atlas's " +
                            std::to_string(atlas_sulci) +
                            "; this does not look like a brain T1 (check the image, or --iso)");
  }
  StageTimer timer(o.segment.surface.quiet);
  timer.begin("align");
  const auto& pm = r.patient.surface.hierarchy.levels;
  matching::AlignmentOptions alignment = o.alignment;
  alignment.threads = o.segment.surface.threads;
  r.alignment = matching::align_surfaces(
      {pm.back().mesh.vertices, ps.levels.back().curvature.normals},
      {atlas.meshes.back().vertices, atlas.segmentation.levels.back().curvature.normals}, alignment);
  timer.end();
  timer.begin("match");
  r.levels = matching::match_hierarchy(ps, atlas.segmentation, r.alignment.transform, o.match);
  timer.end();
  timer.begin("deform");
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> landmarks;
  for (const auto& m : r.levels[0].matches)
    landmarks.emplace_back(ps.levels[0].nodes[m.patient - 1].centroid,
                           atlas.segmentation.levels[0].nodes[m.atlas - 1].centroid);
  const int dense = std::min(2, levels - 1);
  auto moving = matching::classed_points(pm[dense].mesh, ps.levels[dense].curvature);
  auto fixed = matching::classed_points(atlas.meshes[dense], atlas.segmentation.levels[dense].curvature);
  if (o.sulcus_pairs) {
    matching::assign_sulcus_groups(ps.levels[dense].sulcus, atlas.segmentation.levels[dense].sulcus,
                                   r.levels[dense], &moving, &fixed);
  }
  r.map = matching::fit_deformation(moving, fixed, r.levels.back().transform, landmarks, o.deformation);
  timer.end();
  timer.begin("transfer");
  // A parcellation of the whole cortex paints the whole ribbon; an atlas that labels only
  // some of it (coverage below one half) also decides how far its labels reach, and keeps
  // the narrow vote that does not erode thin labels.
  r.gated = atlas.ribbon_coverage < 0.5;
  transfer::SurfaceTransferOptions surface = o.surface;
  surface.threads = o.segment.surface.threads;
  if (!r.gated) surface.neighbours = o.surface.parcellation_neighbours;
  r.vertex_labels = transfer::transfer_surface_labels(
      pm[0].mesh, matching::concave_flags(ps.levels[0].curvature), r.map, atlas.meshes[0],
      matching::concave_flags(atlas.segmentation.levels[0].curvature), atlas.vertex_labels, surface);
  transfer::PaintOptions paint = o.paint;
  paint.threads = o.segment.surface.threads;
  paint.ribbon_low =
      0.5 * r.patient.surface.isovalue.pial;  // inside the brain; the atlas gate decides about CSF
  paint.ribbon_high = r.patient.surface.isovalue.white;
  const auto carry = [&r](const Eigen::Vector3d& x) { return r.map.apply(x); };
  r.dseg = r.gated ? transfer::paint_ribbon(t1, pm[0].mesh, r.vertex_labels, paint, carry, &atlas.labels)
                   : transfer::paint_ribbon(t1, pm[0].mesh, r.vertex_labels, paint);
  transfer::paint_volume_labels(t1, paint, carry, atlas.labels, atlas.volume_labels, &r.dseg);
  if (o.segment.pictures) {
    std::map<int, std::array<std::uint8_t, 3>> colour;
    for (const auto& e : atlas.lut) colour[e.index] = e.rgb;
    r.label_slices = volume::render_label_slices(t1, r.dseg, [&colour](int l) {
      const auto it = colour.find(l);
      return it == colour.end() ? std::array<std::uint8_t, 3>{255, 255, 255} : it->second;
    });
  }
  timer.end();
  r.stage_seconds = timer.stages();
}

}  // namespace

TransferResult run_transfer(const fs::path& patient, const Atlas& atlas, const TransferOptions& o) {
  TransferResult r;
  volume::Volume t1;  // the patient image as read, for the ribbon painting
  r.patient = run_segment(patient, o.segment, &t1);
  match_and_transfer(patient, t1, atlas, o, &r);
  return r;
}

TransferResult run_transfer(const fs::path& patient, const fs::path& atlas_dir, const TransferOptions& o,
                            Atlas* atlas) {
  read_atlas_manifest(atlas_dir);  // a wrong atlas fails before any work
  TransferResult r;
  volume::Volume t1;
  if (worker_count(o.segment.surface.threads) < 2) {
    *atlas = load_atlas(atlas_dir);
    r.patient = run_segment(patient, o.segment, &t1);
  } else {
    auto loading = std::async(std::launch::async, [&atlas_dir] { return load_atlas(atlas_dir); });
    try {
      r.patient = run_segment(patient, o.segment, &t1);
    } catch (...) {
      loading.wait();
      throw;
    }
    *atlas = loading.get();
  }
  match_and_transfer(patient, t1, *atlas, o, &r);
  return r;
}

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
  const double voxel_mm3 = std::abs(r.dseg.geometry.voxel_to_ras.topLeftCorner<3, 3>().determinant());
  std::map<int, long long> voxels;
  for (float v : r.dseg.voxels)
    if (v != 0) ++voxels[static_cast<int>(std::lround(v))];
  std::map<int, std::pair<double, double>> area;  // label -> (area, sum area * H)
  for (std::size_t v = 0; v < r.vertex_labels.size(); ++v) {
    auto& a = area[r.vertex_labels[v]];
    a.first += c0.area[v];
    a.second += c0.area[v] * c0.mean[v];
  }
  std::ostringstream stats;
  stats << "index\tname\tvolume_mm3\tsurface_area_mm2\tmean_curvature_per_mm\n";
  for (const auto& e : atlas.lut) {
    if (e.index == 0) continue;
    const auto it = area.find(e.index);
    const double a = it == area.end() ? 0.0 : it->second.first;
    const double h = a > 0 ? it->second.second / a : std::nan("");
    stats << e.index << '\t' << e.name << '\t'
          << static_cast<double>(voxels.count(e.index) ? voxels[e.index] : 0) * voxel_mm3 << '\t' << a << '\t'
          << (std::isnan(h) ? std::string("n/a") : std::to_string(h)) << '\n';
  }
  write_file_atomically(dir / "stats.tsv", stats.str());
  if (o.segment.pictures) {
    std::map<int, render::Rgb> colour;
    for (const auto& e : atlas.lut) colour[e.index] = {e.rgb[0], e.rgb[1], e.rgb[2]};
    std::vector<render::Rgb> colours;
    for (int l : r.vertex_labels)
      colours.push_back(l == 0 || !colour.count(l) ? render::Rgb{200, 200, 200} : colour[l]);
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
  json j = {{"brainmatch_version", version()},
            {"command_line", command_line},
            {"atlas", fs::absolute(atlas.dir).string()},
            {"alignment",
             {{"patient_to_atlas_matrix", matrix(r.alignment.transform.matrix())},
              {"chosen_start", r.alignment.chosen}}},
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
