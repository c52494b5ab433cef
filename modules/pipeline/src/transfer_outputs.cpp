// The transfer job's outputs: the label volume and its table and sidecar, the surface labels
// and confidence, match/, the stats, morph and sulcus tables, the qc pictures and transfer.json.
#include <cmath>
#include <functional>
#include <map>
#include <sstream>

#include "atlas_files.h"
#include "gifti_arrays.h"
#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/core/png.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/core/version.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/core/output_names.h"
#include "brainmatch/hemisphere/hemisphere.h"
#include "brainmatch/matching/nearest.h"
#include "brainmatch/morphometry/label_table.h"
#include "brainmatch/segmentation/convex_hull.h"
#include "brainmatch/render/render.h"
#include "brainmatch/render/text.h"
#include "segment_outputs.h"
#include "brainmatch/volume/io.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json matrix_json(const Eigen::Matrix4d& m) {
  json rows = json::array();
  for (int i = 0; i < 4; ++i) rows.push_back({m(i, 0), m(i, 1), m(i, 2), m(i, 3)});
  return rows;
}

// What the deformation's intensity pairs did (DeformationOptions::intensity_iterations).
json intensity_json(const AtlasTransfer& a, const TransferOptions& o) {
  const matching::IntensityFit& f = a.map.intensity_fit();
  if (o.deformation.intensity_iterations == 0)
    return {{"used", false}, {"why", "off (intensity iterations 0)"}};
  if (!a.atlas_image)
    return {{"used", false},
            {"why",
             "the atlas stores no brain image (built before brainmatch stored one): surface pairs only; "
             "rebuild the atlas with `brainmatch atlas build` for the intensity pairs"}};
  if (f.iterations == 0)
    return {{"used", false}, {"why", "too few patient voxels inside the atlas image: surface pairs only"}};
  return {{"used", true},
          {"iterations", f.iterations},
          {"pairs_last_iteration", f.pairs},
          {"weight", o.deformation.intensity_weight},
          {"patient_voxels_requested", o.intensity_voxels},
          {"steepest_share", o.intensity_voxel_share},
          {"atlas_from_patient_intensity",
           {{"gain", f.gain},
            {"bias", f.bias},
            {"model", o.deformation.intensity_offset ? "gain and offset" : "gain"}}},
          {"intensity_ratio", o.deformation.ratio_spacing_mm > 0
                                  ? json{{"grid_mm", o.deformation.ratio_spacing_mm},
                                         {"smoothness", o.deformation.ratio_smoothness},
                                         {"lowest", f.ratio_low},
                                         {"highest", f.ratio_high}}
                                  : json{{"used", false}}},
          {"median_atlas_gradient_per_mm", f.gradient_scale}};
}

// One atlas's alignment, matching and map, as transfer.json reports them.
json atlas_json(const AtlasTransfer& a, const Atlas& atlas, const TransferOptions& o) {
  json levels = json::array();
  for (std::size_t k = 0; k < a.levels.size(); ++k) {
    const auto& l = a.levels[k];
    double res = 0;
    for (const auto& m : l.matches) res += m.residual_mm;
    levels.push_back(
        {{"level", k},
         {"matched", l.matches.size()},
         {"unmatched_patient", l.unmatched_patient},
         {"unmatched_atlas", l.unmatched_atlas},
         {"mean_residual_mm", l.matches.empty() ? 0.0 : res / static_cast<double>(l.matches.size())}});
  }
  double runner_up = 0;  // the best score of the other starts
  for (std::size_t k = 0; k < a.alignment.starts.size(); ++k)
    if (static_cast<int>(k) != a.alignment.chosen) runner_up = std::max(runner_up, a.alignment.starts[k].score);
  json times = json::object();
  for (const auto& [name, s] : a.stage_seconds) times[name] = s;
  json mean_fit = nullptr;
  if (!a.fit.empty()) {
    double sum = 0;
    for (double w : a.fit) sum += w;
    mean_fit = sum / static_cast<double>(a.fit.size());
  }
  return {
      {"atlas", fs::absolute(atlas.dir).string()},
      {"hemisphere_vote", a.hemisphere_vote
                              ? "each patient hemisphere voted on by the atlas's same hemisphere"
                              : "off: the atlas records no mid-sagittal plane (built before the "
                                "hemisphere split; rebuild it)"},
      {"alignment",
       {{"patient_to_atlas_matrix", matrix_json(a.alignment.transform.matrix())},
        {"chosen_start", a.alignment.chosen},
        {"score", a.alignment.starts[a.alignment.chosen].score},
        {"dense_level_agreement", a.alignment_agreement},
        {"runner_up_score", runner_up},
        {"trimmed_rms_mm", a.alignment.starts[a.alignment.chosen].trimmed_rms_mm},
        {"scale", a.alignment.transform.scale}}},
      {"levels", levels},
      {"deformation",
       {{"nodes", a.map.nodes().size()},
        {"largest_node_translation_mm", a.map.largest_displacement()},
        {"reverse_pair_weight", o.deformation.reverse_weight},
        {"sulcus_consistent_pairs", o.sulcus_pairs},
        {"surface_offset_mm", a.map.surface_offset()},
        {"surface_offset_rule",
         o.deformation.keep_surface_offset
             ? "kept: one offset along the normals shared by all point-to-plane pairs, fitted with the map "
               "(positive: the patient's surface lies outside the atlas's); where an isovalue puts a surface "
               "is not anatomy"
             : "closed by the map"},
        {"function_tolerance", o.deformation.function_tolerance},
        {"intensity_pairs", intensity_json(a, o)}}},
      {"mean_local_fit_weight", mean_fit},
      {"timings_seconds", times}};
}

void write_matches(const fs::path& dir, const AtlasTransfer& a) {
  fs::create_directories(dir);
  for (std::size_t k = 0; k < a.levels.size(); ++k) {
    std::ostringstream m;
    m << "patient_node\tatlas_node\tcost\tresidual_mm\n";
    for (const auto& x : a.levels[k].matches)
      m << x.patient << '\t' << x.atlas << '\t' << x.cost << '\t' << x.residual_mm << '\n';
    write_file_atomically(dir / ("level-" + std::to_string(k) + ".tsv"), m.str());
  }
}

// The coarsest level of patient and atlas, each matched pair of sulci in one colour on both,
// unmatched sulci dark grey: qc/matched-sulci.png.
RgbImage matched_sulci_picture(const TransferResult& r, const Atlas& atlas) {
  const auto& pm = r.patient.surface.hierarchy.levels.back().mesh;
  const auto& ps = r.patient.segmentation.levels.back().sulcus;
  const auto& am = atlas.meshes.back();
  const auto& as = atlas.segmentation.levels.back().sulcus;
  const auto& matches = r.atlases[0].levels.back().matches;
  std::map<int, int> patient_pair, atlas_pair;  // sulcus id -> pair number (1-based)
  for (std::size_t i = 0; i < matches.size(); ++i) {
    patient_pair[matches[i].patient] = static_cast<int>(i) + 1;
    atlas_pair[matches[i].atlas] = static_cast<int>(i) + 1;
  }
  const auto colours = [](const std::vector<int>& sulcus, const std::map<int, int>& pair) {
    std::vector<Rgb> c(sulcus.size(), Rgb{228, 228, 228});
    for (std::size_t v = 0; v < sulcus.size(); ++v) {
      if (sulcus[v] <= 0) continue;
      const auto it = pair.find(sulcus[v]);
      c[v] = it == pair.end() ? Rgb{110, 110, 110} : label_colour(it->second);
    }
    return c;
  };
  render::RenderOptions ro;
  ro.width = 420;
  ro.height = 340;
  const std::vector<render::View> views{render::View::kLeft, render::View::kRight, render::View::kTop};
  const auto row = [&](const mesh::TriangleMesh& m, const std::vector<Rgb>& c, const std::string& name) {
    RgbImage named = render::with_view_names(render::render_views(m, c, views, ro), views, ro.width);
    RgbImage band(named.width, render::line_height(render::Font::kLarge) + 6);
    std::fill(band.pixels.begin(), band.pixels.end(), std::uint8_t{255});
    render::draw_text(band, 6, 3, name, Rgb{20, 20, 20}, render::Font::kLarge);
    return render::vstack({band, named});
  };
  const RgbImage both = render::vstack({row(pm, colours(ps, patient_pair), "patient"),
                                        row(am, colours(as, atlas_pair), "atlas (" + atlas.dir.filename().string() + ")")});
  const std::size_t sulci = r.patient.segmentation.levels.back().nodes.size();
  return render::with_header(both, r.patient.surface.subject + ": matched sulci, coarsest level",
                             std::to_string(matches.size()) + " of " + std::to_string(sulci) +
                                 " patient sulci matched; one colour per matched pair on both brains, unmatched "
                                 "sulci dark grey");
}

// qc/thumbnail.png: the coarsest level from the left, coloured by label (the cohort index).
RgbImage thumbnail(const TransferResult& r, const std::map<int, Rgb>& colour) {
  const auto& level = r.patient.surface.hierarchy.levels.back();
  const std::vector<int> coarse = mesh::coarse_majority(level.ancestor, r.vertex_labels, level.mesh.vertices.size());
  std::vector<Rgb> c(coarse.size(), kUnlabelledColour);
  for (std::size_t v = 0; v < coarse.size(); ++v) {
    const auto it = colour.find(coarse[v]);
    if (coarse[v] != 0 && it != colour.end()) c[v] = it->second;
  }
  render::RenderOptions ro;
  ro.width = 200;
  ro.height = 160;
  return render::render_view(level.mesh, c, render::View::kLeft, ro);
}

}  // namespace

namespace {

// morph.tsv: per atlas label, the aparc.stats-like columns over the patient's level-0 vertices
// (morphometry::label_morphometry), with the sulcal depth below the convex hull of the surface.
void write_morphometry_table(const fs::path& path, const TransferResult& r, const std::vector<LutEntry>& lut,
                             const std::vector<int>& labels, const std::vector<double>& depth) {
  const auto& m0 = r.patient.surface.hierarchy.levels.front().mesh;
  const auto& c0 = r.patient.segmentation.levels[0].curvature;
  std::vector<double> thickness = r.patient.surface.thickness;
  if (thickness.size() != m0.vertices.size()) thickness.assign(m0.vertices.size(), 0.0);
  const auto rows = morphometry::label_morphometry(labels, c0.area, thickness, c0.mean, c0.gaussian, depth);
  std::ostringstream t;
  t << "index\tname\tNumVert\tSurfArea_mm2\tGrayVol_mm3\tThickAvg_mm\tThickStd_mm\tMeanCurv_per_mm"
       "\tGausCurv_per_mm2\tSulcalDepthMean_mm\tSulcalDepthMax_mm\n";
  char buf[512];
  for (const auto& e : lut) {
    if (e.index == 0) continue;
    const auto it = rows.find(e.index);
    if (it == rows.end()) {
      t << e.index << '\t' << e.name << "\t0\t0\t0\tn/a\tn/a\tn/a\tn/a\tn/a\tn/a\n";
      continue;
    }
    const morphometry::LabelMorphometry& m = it->second;

    std::snprintf(buf, sizeof buf, "\t%lld\t%.2f\t%.2f\t%.4f\t%.4f\t%.6f\t%.6f\t%.4f\t%.4f\n", m.vertices,
                  m.area_mm2, m.grey_volume_mm3, m.thickness_mean_mm, m.thickness_std_mm, m.mean_curvature,
                  m.gaussian_curvature, m.depth_mean_mm, m.depth_max_mm);
    t << e.index << '\t' << e.name << buf;
  }
  write_file_atomically(path, t.str());
}

// sulci.tsv: the level-0 sulci (the finest segmentation) with their size, depth below the
// convex hull and length, and the atlas label that covers most of each one's area (its share
// is of the whole sulcus, unlabelled vertices included).
void write_sulcus_table(const fs::path& path, const TransferResult& r, const std::vector<LutEntry>& lut) {
  const auto& seg = r.patient.segmentation.levels[0];
  const auto& area = seg.curvature.area;
  std::map<int, std::string> names;
  for (const auto& e : lut) names[e.index] = e.name;
  std::vector<std::map<int, double>> cover(seg.nodes.size() + 1);  // sulcus id -> label -> area
  for (std::size_t v = 0; v < seg.sulcus.size() && v < r.vertex_labels.size(); ++v)
    if (seg.sulcus[v] > 0) cover[static_cast<std::size_t>(seg.sulcus[v])][r.vertex_labels[v]] += area[v];
  std::ostringstream t;
  t << "sulcus\tvertices\tarea_mm2\tdepth_mm\tlength_mm\tparent_level1\tatlas_index\tatlas_name\tatlas_share\n";
  char buf[256];
  for (const auto& n : seg.nodes) {
    int best = 0;
    double best_area = -1, total = 0;
    for (const auto& [label, a] : cover[static_cast<std::size_t>(n.id)]) {  // ties: the lowest index
      total += a;
      if (label > 0 && a > best_area) {  // unlabelled vertices count in the share, never win
        best_area = a;
        best = label;
      }
    }
    std::snprintf(buf, sizeof buf, "%d\t%d\t%.2f\t%.3f\t%.2f\t%d\t", n.id, n.vertex_count, n.area_mm2, n.depth_mm,
                  n.extent_mm, n.parent);
    t << buf;
    if (best == 0 || total <= 0) {
      t << "0\tn/a\tn/a\n";
    } else {
      std::snprintf(buf, sizeof buf, "%.3f", best_area / total);
      t << best << '\t' << (names.count(best) ? names[best] : std::string("n/a")) << '\t' << buf << '\n';
    }
  }
  write_file_atomically(path, t.str());
}

// A per-vertex GIFTI of the whole level-0 surface restricted to the vertices `rows` (in that
// order), recording `structure`.
mesh::GiftiFile slice_vertices(const mesh::GiftiFile& whole, const std::vector<int>& rows,
                               const mesh::GiftiStructure& structure) {
  mesh::GiftiFile out = whole;
  for (auto& a : out.arrays) {
    if (a.columns != 1) throw InvalidInputError("hemisphere files: per-vertex arrays of one column expected");
    mesh::GiftiArray sliced = a;
    sliced.rows = static_cast<int>(rows.size());
    sliced.floats.clear();
    sliced.ints.clear();
    for (int v : rows) {
      if (a.is_float) {
        sliced.floats.push_back(a.floats[static_cast<std::size_t>(v)]);
      } else {
        sliced.ints.push_back(a.ints[static_cast<std::size_t>(v)]);
      }
    }
    a = std::move(sliced);
  }
  mesh::set_structure(out, structure);
  return out;
}

json split_json(const hemisphere::HemisphereSurface& h) {
  const mesh::EdgeCounts e = mesh::count_edges(h.mesh);
  return {{"vertices", h.mesh.vertex_count()},
          {"faces", h.mesh.face_count()},
          {"area_mm2", mesh::surface_area(h.mesh)},
          {"boundary_edges", e.boundary_edges},
          {"euler_characteristic", h.mesh.vertex_count() - e.edges + h.mesh.face_count()}};
}

// The hemispheres the hemisphere files are cut by: level 0 cut into its left and right
// cortex (hemisphere::cortex_mask drops the cerebellum, the brainstem and, for a
// parcellation, the unlabelled medial wall; hemisphere::split_hemispheres cuts at the
// mid-sagittal plane), the other surface cut by the hemisphere of each vertex's nearest
// level-0 vertex, and each part's counts for transfer.json (one job of write_transfer_outputs).
struct HemisphereParts {
  hemisphere::CortexMask cortex;
  hemisphere::HemisphereSplit split, second;
  json left, right;
};

HemisphereParts split_into_hemispheres(const TransferResult& r, const Atlas& atlas,
                                       const std::vector<int>& second_nearest) {
  const SurfaceResult& s = r.patient.surface;
  const auto& m0 = s.hierarchy.levels.front().mesh;
  const auto& c0 = r.patient.segmentation.levels[0].curvature;
  std::vector<std::string> lut_names;
  std::vector<int> lut_index;
  for (const auto& e : atlas.lut) {
    lut_names.push_back(e.name);
    lut_index.push_back(e.index);
  }
  HemisphereParts p;
  const auto built = [](const mesh::VertexAdjacency& a) { return a.offsets.empty() ? nullptr : &a; };
  p.cortex = hemisphere::cortex_mask(m0, r.vertex_labels, c0.area, lut_names, lut_index, 300.0,
                                     built(r.level0_adjacency));
  p.split = hemisphere::split_hemispheres(m0, s.midsagittal.plane, p.cortex.keep, built(r.level0_adjacency));
  if (!s.second_surface.faces.empty()) {
    std::vector<int> white_side(m0.vertices.size(), -1);
    for (int v : p.split.left.source_vertex) white_side[static_cast<std::size_t>(v)] = 0;
    for (int v : p.split.right.source_vertex) white_side[static_cast<std::size_t>(v)] = 1;
    std::vector<int> side(s.second_surface.vertices.size());
    for (std::size_t i = 0; i < side.size(); ++i)
      side[i] = white_side[static_cast<std::size_t>(second_nearest[i])];
    p.second = hemisphere::split_by_side(s.second_surface, side, built(r.second_adjacency));
  }
  const bool has_second = !p.second.left.mesh.faces.empty() || !p.second.right.mesh.faces.empty();
  p.left = split_json(p.split.left);
  p.right = split_json(p.split.right);
  if (has_second) {
    p.left["second_surface"] = split_json(p.second.left);
    p.right["second_surface"] = split_json(p.second.right);
  }
  return p;
}

// The hemisphere files of `parts`: level 0's per-vertex files and morphometry table restricted
// to each hemisphere. Returns transfer.json's "hemispheres".
json write_hemisphere_outputs(const OutputNames& names, const TransferResult& r, const Atlas& atlas,
                              const HemisphereParts& parts, const mesh::GiftiFile& confidence,
                              const std::vector<double>& depth, bool pictures, int threads) {
  const SurfaceResult& s = r.patient.surface;
  const auto& m0 = s.hierarchy.levels.front().mesh;
  const auto& c0 = r.patient.segmentation.levels[0].curvature;
  const hemisphere::CortexMask& cortex = parts.cortex;
  const hemisphere::HemisphereSplit& split = parts.split;
  const hemisphere::HemisphereSplit& second = parts.second;
  const mesh::GiftiFile shape = shape_gifti(c0, s.structure);
  const auto& seg0 = r.patient.segmentation.levels[0];
  const mesh::GiftiFile classes = classes_gifti(c0, s.structure);
  const mesh::GiftiFile sulci = region_labels_gifti(seg0.sulcus, static_cast<int>(seg0.nodes.size()), "sulcus",
                                                    "sulcus id", s.structure);
  const mesh::GiftiFile gyri = region_labels_gifti(seg0.gyrus, static_cast<int>(seg0.gyrus_parent.size()) - 1,
                                                   "gyrus", "gyrus id", s.structure);
  const mesh::GiftiFile labels = label_gifti(r.vertex_labels, atlas.lut, "atlas label (transferred)", s.structure);
  mesh::GiftiFile thickness;
  thickness.metadata["generated_by"] = "brainmatch " + version();
  if (s.thickness.size() == m0.vertices.size())
    thickness.arrays.push_back(float_array(s.thickness,
                                           "cortical thickness (mm): symmetric closest-point distance between the "
                                           "white and pial surfaces, capped at 5 mm"));
  const std::string& set = atlas.label_set;
  json out = {{"method", "the level-0 surface cut at the mid-sagittal plane (run.json midsagittal_plane), pieces "
                         "the plane put on the wrong side of the fissure given back, one fan per vertex, the "
                         "largest component per side"},
              {"cortex", {{"labelled_area_share", cortex.labelled_area_share},
                          {"unlabelled_vertices_dropped", cortex.unlabelled_dropped},
                          {"dropped_area_mm2", cortex.dropped_area_mm2},
                          {"rule", "dropped: connected regions of at least 300 mm2 labelled cerebellum, vermis, "
                                   "brainstem or a deep nucleus, or unlabelled when the labels cover half of the "
                                   "surface or more"}}},
              {"reassigned_pieces", split.reassigned_components},
              {"cut_faces", split.cut_faces},
              {"level0_vertices_in_neither", split.dropped_vertices}};
  // Each file is a job of its own (on `threads` threads); each writes only its file, so the
  // bytes do not depend on the thread count.
  std::vector<std::function<void()>> jobs;
  const bool has_second = !second.left.mesh.faces.empty() || !second.right.mesh.faces.empty();
  for (const char h : {'L', 'R'}) {
    const hemisphere::HemisphereSurface& part = h == 'L' ? split.left : split.right;
    mesh::GiftiStructure structure = s.structure;
    structure.primary = h == 'L' ? "CortexLeft" : "CortexRight";
    const OutputNames hn = names.hemisphere(h);
    const std::vector<int>& rows = part.source_vertex;
    jobs.emplace_back([&, h, structure, hn] {
      mesh::GiftiFile surface = mesh::surface_to_gifti(part.mesh, structure);
      surface.metadata["generated_by"] = "brainmatch " + version();
      surface.metadata["source_image"] = fs::absolute(s.input).string();
      surface.metadata["hemisphere"] = h == 'L' ? "left" : "right";
      mesh::write_gifti(hn.surface_level(0), surface);
    });
    if (has_second) {
      const hemisphere::HemisphereSurface& other = h == 'L' ? second.left : second.right;
      jobs.emplace_back([&, structure, hn] {
        mesh::GiftiStructure other_structure = structure;
        other_structure.secondary = s.surface == volume::SurfaceKind::kWhite ? "Pial" : "GrayWhite";
        mesh::GiftiFile g = mesh::surface_to_gifti(other.mesh, other_structure);
        g.metadata["generated_by"] = "brainmatch " + version();
        g.metadata["isovalue"] = std::to_string(s.second_isovalue);
        mesh::write_gifti(hn.second_surface(), g);
      });
    }
    const auto sliced = [&jobs, &rows, structure](fs::path path, const mesh::GiftiFile& whole) {
      jobs.emplace_back([&rows, structure, path, &whole] { mesh::write_gifti(path, slice_vertices(whole, rows, structure)); });
    };
    sliced(hn.curvature(0), shape);
    sliced(hn.classes(0), classes);
    sliced(hn.sulci(0), sulci);
    sliced(hn.gyri(0), gyri);
    if (!thickness.arrays.empty()) sliced(hn.thickness(), thickness);
    sliced(hn.surface_labels(set), labels);
    sliced(hn.surface_confidence(set), confidence);
    jobs.emplace_back([&, structure, hn] {
      mesh::GiftiFile index;
      index.metadata["generated_by"] = "brainmatch " + version();
      index.arrays.push_back(int_array(rows, "NIFTI_INTENT_NONE",
                                       "index of the vertex in the whole-brain level-0 surface " +
                                           names.surface_level(0).filename().string()));
      mesh::set_structure(index, structure);
      mesh::write_gifti(hn.whole_brain_index(), index);
    });
    jobs.emplace_back([&, hn] {
      std::vector<int> own(r.vertex_labels.size(), 0);
      for (int v : rows) own[static_cast<std::size_t>(v)] = r.vertex_labels[static_cast<std::size_t>(v)];
      write_morphometry_table(hn.morph(set), r, atlas.lut, own, depth);
    });
    out[h == 'L' ? "left" : "right"] = h == 'L' ? parts.left : parts.right;
  }
  if (pictures) {  // qc/hemispheres.png: each hemisphere's lateral and medial side, by label (the longest
                   // job: first)
    jobs.insert(jobs.begin(), [&] {
      std::map<int, Rgb> colour;
      for (const auto& e : atlas.lut) colour[e.index] = e.rgb;
      render::RenderOptions ro;
      ro.width = 480;
      ro.height = 360;
      ro.supersample = 1;
      std::vector<RgbImage> rows;
      for (const char h : {'L', 'R'}) {
        const hemisphere::HemisphereSurface& part = h == 'L' ? split.left : split.right;
        std::vector<Rgb> colours;
        for (int v : part.source_vertex) {
          const int l = r.vertex_labels[static_cast<std::size_t>(v)];
          colours.push_back(l == 0 || !colour.count(l) ? Rgb{200, 200, 200} : colour[l]);
        }
        const std::vector<render::View> views =
            h == 'L' ? std::vector<render::View>{render::View::kLeft, render::View::kRight}
                     : std::vector<render::View>{render::View::kRight, render::View::kLeft};
        const std::string name = h == 'L' ? "left" : "right";
        rows.push_back(render::labelled_row(
            {render::render_view(part.mesh, colours, views[0], ro),
             render::render_view(part.mesh, colours, views[1], ro)},
            {"hemi-" + std::string(1, h) + ": " + name + " hemisphere, lateral", "medial"}));
      }
      char line[240];
      std::snprintf(
          line, sizeof line,
          "left %d, right %d vertices; cerebellum, brainstem and medial wall dropped: %.0f mm2; mid-sagittal "
          "plane tilt %.1f deg",
          split.left.mesh.vertex_count(), split.right.mesh.vertex_count(), cortex.dropped_area_mm2,
          s.midsagittal.tilt_deg);
      write_png(
          names.dir / "qc" / "hemispheres.png",
          render::with_header(render::vstack(rows), s.subject + ": the two hemispheres (labels)", line));
    });
  }
  run_jobs(jobs, threads);
  return out;
}

// stats.tsv: per label, its voxel volume, surface area and area-weighted mean curvature on
// level 0, and the mean confidence of its voxels.
void write_label_statistics(const fs::path& path, const TransferResult& r, const std::vector<LutEntry>& lut) {
  const auto& c0 = r.patient.segmentation.levels[0].curvature;
  const auto per_label = transfer::label_statistics(r.dseg, r.vertex_labels, c0.area, c0.mean);
  std::map<int, std::pair<double, long long>> confidence;  // per label: sum over its voxels, count
  for (std::size_t q = 0; q < r.dseg.voxels.size(); ++q) {
    const int l = static_cast<int>(std::lround(r.dseg.voxels[q]));
    if (l == 0) continue;
    auto& c = confidence[l];
    c.first += r.confidence.voxels[q];
    ++c.second;
  }
  std::ostringstream stats;
  stats << "index\tname\tvolume_mm3\tsurface_area_mm2\tmean_curvature_per_mm\tmean_confidence\n";
  for (const auto& e : lut) {
    if (e.index == 0) continue;
    const auto it = per_label.find(e.index);
    const transfer::LabelStatistics l = it == per_label.end() ? transfer::LabelStatistics{} : it->second;
    stats << e.index << '\t' << e.name << '\t' << l.volume_mm3 << '\t' << l.surface_area_mm2 << '\t'
          << (std::isnan(l.mean_curvature_per_mm) ? std::string("n/a") : std::to_string(l.mean_curvature_per_mm))
          << '\t';
    const auto c = confidence.find(e.index);
    if (c == confidence.end()) {
      stats << "n/a\n";
    } else {
      stats << std::to_string(c->second.first / static_cast<double>(c->second.second)) << '\n';
    }
  }
  write_file_atomically(path, stats.str());
}

// The BIDS sidecar of the label volume: what it is and how it was made.
json dseg_sidecar(const TransferResult& r, const std::vector<Atlas>& atlases, const TransferOptions& o) {
  json folders = json::array();
  for (const auto& a : atlases) folders.push_back(fs::absolute(a.dir).lexically_normal().string());
  json j = {{"Description", "atlas labels transferred onto the subject by brainmatch (sulcus-graph matching and a "
                            "dense surface map), on the grid of the input T1"},
            {"Atlas", atlases.front().label_set},
            {"AtlasFolders", folders},
            {"SourceImage", fs::absolute(r.patient.surface.input).lexically_normal().string()},
            {"LabelKind", atlases.front().label_kind}};
  if (atlases.size() > 1)
    j["Fusion"] = o.fusion.method == transfer::FusionMethod::kMajority ? "majority vote" : "locally weighted vote";
  return j;
}

}  // namespace

PatientGeometry patient_geometry(const SegmentResult& r) {
  const SurfaceResult& s = r.surface;
  const auto& m0 = s.hierarchy.levels.front().mesh;
  PatientGeometry g;
  g.level0_depth = segmentation::convex_hull(m0.vertices).depths(m0.vertices);
  if (!s.second_surface.faces.empty()) {
    // The vertices in order, each search bounded by the previous answer (the same vertices).
    const auto nearest_ptr = s.level0_tree && s.level0_tree->holds(m0.vertices)
                                 ? s.level0_tree
                                 : std::make_shared<const matching::NearestPoints>(m0.vertices);
    const matching::NearestPoints& nearest = *nearest_ptr;
    const auto& second = s.second_surface.vertices;
    g.second_nearest.resize(second.size());
    double last_d2 = -1;
    for (std::size_t i = 0; i < second.size(); ++i) {
      unsigned v = 0;
      double d2 = 0;
      nearest.nearest_from(second[i], i > 0 ? second[i - 1] : second[i], last_d2, 1, &v, &d2);
      g.second_nearest[i] = static_cast<int>(v);
      last_d2 = d2;
    }
  }
  return g;
}

void write_transfer_outputs(const fs::path& dir, const TransferResult& r, const std::vector<Atlas>& atlases,
                            const TransferOptions& o, const std::string& command_line) {
  if (atlases.empty() || atlases.size() != r.atlases.size())
    throw InvalidInputError("transfer outputs: one loaded atlas per atlas of the result needed");
  const Atlas& atlas = atlases.front();
  if (r.segment_files_seconds >= 0) {  // written beside the maps
    write_segment_run_json(dir, r.patient, o.segment, command_line, r.segment_files_seconds);
  } else {
    write_segment_outputs(dir, r.patient, o.segment, command_line);
  }
  fs::create_directories(dir / "match");
  const OutputNames names = output_names(dir, r.patient.surface);
  const std::string& set = atlas.label_set;
  const int threads = o.segment.surface.threads;
  mesh::GiftiFile confidence_file;  // also cut into the hemispheres' files below
  confidence_file.metadata["generated_by"] = "brainmatch " + version();
  confidence_file.arrays.push_back(float_array(
      std::vector<double>(r.vertex_confidence.begin(), r.vertex_confidence.end()),
      "label confidence: the share of the (fused) vote that went to the vertex's label"));
  mesh::set_structure(confidence_file, r.patient.surface.structure);
  // Every file is a job of its own on `threads` threads, the longest first; each job writes
  // only its own file, so the bytes do not depend on the thread count. The hemisphere split is
  // computed beside the first files; the files cut by it come after.
  HemisphereParts parts;
  // The patient's label-free parts: computed beside the maps, or here before the split.
  const bool have_geometry = !r.level0_depth.empty();
  PatientGeometry computed;
  const std::vector<double>& depth = have_geometry ? r.level0_depth : computed.level0_depth;
  const std::vector<int>& second_nearest = have_geometry ? r.second_nearest : computed.second_nearest;
  const auto& m0 = r.patient.surface.hierarchy.levels.front().mesh;
  std::vector<std::function<void()>> jobs;
  jobs.emplace_back([&] {
    if (!have_geometry) computed = patient_geometry(r.patient);
    parts = split_into_hemispheres(r, atlas, second_nearest);
  });
  jobs.emplace_back(
      [&] { volume::write_nifti(names.confidence(set), r.confidence, volume::NiftiType::kFloat32); });
  jobs.emplace_back([&] {
    volume::write_nifti(names.dseg(set, "nii.gz"), r.dseg, label_type(r.dseg));
    write_file_atomically(names.dseg(set, "tsv"), lut_to_tsv(atlas.lut));
    write_file_atomically(names.dseg(set, "json"), dseg_sidecar(r, atlases, o).dump(2) + "\n");
  });
  jobs.emplace_back([&] {
    mesh::write_gifti(
        names.surface_labels(set),
        label_gifti(r.vertex_labels, atlas.lut, "atlas label (transferred)", r.patient.surface.structure));
  });
  jobs.emplace_back([&] { mesh::write_gifti(names.surface_confidence(set), confidence_file); });
  jobs.emplace_back([&] {
    if (r.atlases.size() == 1) {
      write_matches(dir / "match", r.atlases[0]);
    } else {
      for (std::size_t k = 0; k < r.atlases.size(); ++k)
        write_matches(dir / "match" / ("atlas-" + std::to_string(k + 1)), r.atlases[k]);
    }
  });
  jobs.emplace_back([&] { write_label_statistics(names.stats(set), r, atlas.lut); });
  jobs.emplace_back([&] { write_sulcus_table(names.sulcus_table(), r, atlas.lut); });
  jobs.emplace_back([&] { write_morphometry_table(names.morph(set), r, atlas.lut, r.vertex_labels, depth); });
  if (o.segment.pictures) {  // each picture a job of its own too, right after the split (the longest)
    std::map<int, Rgb> colour;
    for (const auto& e : atlas.lut) colour[e.index] = e.rgb;
    const auto picture = [&jobs](std::function<void()> job) {
      jobs.insert(jobs.begin() + 1, std::move(job));
    };
    picture([&] {
      if (r.label_slices.width > 0) write_png(dir / "qc" / "labels-slices.png", r.label_slices);
      if (r.confidence_slices.width > 0) write_png(dir / "qc" / "confidence-slices.png", r.confidence_slices);
    });
    picture([&, colour] { write_png(dir / "qc" / "thumbnail.png", thumbnail(r, colour)); });
    picture([&] { write_png(dir / "qc" / "matched-sulci.png", matched_sulci_picture(r, atlas)); });
    picture([&, colour] {
      std::vector<Rgb> colours;
      for (int l : r.vertex_labels)
        colours.push_back(l == 0 || !colour.count(l) ? Rgb{200, 200, 200} : colour.at(l));
      render::RenderOptions ro;
      ro.width = 640;
      ro.height = 520;
      ro.supersample = 1;
      write_png(
          dir / "qc" / "level-0-atlas-labels.png",
          framed_views(render::render_views(
                           m0, colours, {render::View::kLeft, render::View::kRight, render::View::kTop}, ro),
                       r.patient.surface.subject + ": transferred labels on the surface",
                       std::to_string(m0.vertex_count()) +
                           " vertices (level 0); unlabelled vertices grey; label "
                           "legend in qc/labels-slices.png"));
    });
  }
  run_jobs(jobs, threads);
  const json hemispheres =
      write_hemisphere_outputs(names, r, atlas, parts, confidence_file, depth, o.segment.pictures, threads);
  json times = json::object();
  for (const auto& [name, s] : r.stage_seconds) times[name] = s;
  json j = {{"brainmatch_version", version()}, {"command_line", command_line}, {"subject", r.patient.surface.subject}};
  if (r.atlases.size() == 1) {  // one atlas: its fields at the top level
    const json one = atlas_json(r.atlases[0], atlas, o);
    for (auto it = one.begin(); it != one.end(); ++it)
      if (it.key() != "timings_seconds" && it.key() != "mean_local_fit_weight") j[it.key()] = it.value();
  } else {
    json list = json::array();
    for (std::size_t k = 0; k < r.atlases.size(); ++k) list.push_back(atlas_json(r.atlases[k], atlases[k], o));
    j["atlases"] = list;
    j["fusion"] = {{"method", o.fusion.method == transfer::FusionMethod::kMajority ? "majority" : "locally weighted"},
                   {"fit_normal_weight", o.fit.normal_weight},
                   {"fit_distance_weight_per_mm", o.fit.distance_weight},
                   {"fit_patch_passes", o.fit.patch_passes}};
  }
  double confidence_sum = 0;
  for (float c : r.vertex_confidence) confidence_sum += c;
  j["mean_vertex_confidence"] =
      r.vertex_confidence.empty() ? 0.0 : confidence_sum / static_cast<double>(r.vertex_confidence.size());
  j["ribbon_mm"] = o.paint.ribbon_mm;
  j["ribbon_painting"] = r.gated ? "gated by the atlas label extent (atlas ribbon coverage < 0.5)"
                                 : "whole ribbon (atlas ribbon coverage >= 0.5)";
  j["atlas_label_kind"] = atlas.label_kind;
  j["volume_labels_through_the_map"] = atlas.volume_labels;
  j["volume_labels_reach_mm"] = o.paint.volume_reach_mm;
  j["volume_atlas_extent"] =
      !r.volume_atlas    ? "the ribbon painting's (a surface atlas)"
      : r.fill_by_tissue ? "the atlas's: unlabelled where the atlas labels nothing within "
                           "volume_atlas_fill_mm of the map's image, "
                           "or where its tissue there (CSF, grey, white by its isovalues) is the patient's"
                         : "the atlas's: unlabelled where the atlas labels nothing within "
                           "volume_atlas_fill_mm of the map's image";
  j["volume_atlas_fill_mm"] = o.paint.volume_fill_mm;
  j["surface_vote_neighbours"] = r.gated ? o.surface.neighbours : o.surface.parcellation_neighbours;
  j["surface_vote_voter_spacing_mm"] =
      r.gated ? o.surface.voter_spacing_mm : o.surface.parcellation_voter_spacing_mm;
  j["surface_label_smoothing_passes"] = o.surface.smoothing_passes;
  j["hemispheres"] = hemispheres;
  j["timings_seconds"] = times;
  j["peak_rss_bytes"] = peak_rss_bytes();
  write_file_atomically(dir / "transfer.json", j.dump(2) + "\n");
}

}  // namespace brainmatch::pipeline