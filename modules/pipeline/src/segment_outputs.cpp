// The segment job's output writers: per-level GIFTI label, shape and graph files, the qc
// pictures, graph/hierarchy.json and run.json.
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/core/png.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/core/version.h"
#include "brainmatch/segmentation/graph.h"
#include "gifti_arrays.h"
#include "run_json.h"
#include "segment_outputs.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::array<float, 4> rgba(std::uint8_t r, std::uint8_t g, std::uint8_t b, float alpha = 1.0f) {
  return {r / 255.0f, g / 255.0f, b / 255.0f, alpha};
}

}  // namespace

mesh::GiftiFile region_labels_gifti(const std::vector<int>& region, int count, const std::string& prefix,
                                    const std::string& name, const mesh::GiftiStructure& structure) {
  mesh::GiftiFile f;
  f.metadata["generated_by"] = "brainmatch " + version();
  f.labels.push_back({0, "none", {0.8f, 0.8f, 0.8f, 0.0f}});
  for (int i = 1; i <= count; ++i) {
    const auto c = label_colour(i);
    f.labels.push_back({i, prefix + "-" + std::to_string(i), rgba(c.r, c.g, c.b)});
  }
  f.arrays.push_back(int_array(region, "NIFTI_INTENT_LABEL", name));
  mesh::set_structure(f, structure);
  return f;
}

namespace {

void write_region_labels(const fs::path& path, const std::vector<int>& region, int count,
                         const std::string& prefix, const std::string& name,
                         const mesh::GiftiStructure& structure) {
  mesh::write_gifti(path, region_labels_gifti(region, count, prefix, name, structure));
}

std::vector<Rgb> class_colours(const curvature::Curvature& c) {
  std::vector<Rgb> out;
  out.reserve(c.classes.size());
  for (auto cls : c.classes) out.push_back(curvature::class_colour(cls));
  return out;
}

const std::vector<render::View>& picture_views() {
  static const std::vector<render::View> views{render::View::kLeft, render::View::kRight, render::View::kTop};
  return views;
}

constexpr int kPictureWidth = 640;

std::vector<render::LegendEntry> classes_legend() {
  std::vector<render::LegendEntry> legend;
  for (int c = 1; c <= 4; ++c) {
    const auto cls = static_cast<curvature::SurfaceClass>(c);
    legend.push_back({curvature::class_colour(cls), curvature::class_name(cls)});
  }
  return legend;
}

std::string classes_title(const std::string& subject, std::size_t k) {
  return subject + ": level " + std::to_string(k) + ", curvature classes (Table 1)";
}

std::string level_subtitle(const mesh::TriangleMesh& m) {
  return std::to_string(m.vertex_count()) + " vertices, " + std::to_string(m.face_count()) + " faces";
}

render::RenderOptions picture_options(const mesh::TriangleMesh& m) {
  render::RenderOptions o;
  o.width = kPictureWidth;
  o.height = 520;
  // Dense levels have sub-pixel triangles already; supersampling them only costs time.
  o.supersample = m.vertex_count() > 100000 ? 1 : 2;
  return o;
}

// The sulci picture of level k (and its classes picture unless `classes_too` is false): one
// rasterisation per view (`raster` when given, which must be of `m`), shaded per picture (the
// same bytes as rendering each alone).
void write_pictures(const fs::path& dir, std::size_t k, const mesh::TriangleMesh& m,
                    const segmentation::LevelSegmentation& seg, bool classes_too,
                    const render::Rasterisation* raster, const std::string& subject) {
  const render::RenderOptions o = picture_options(m);
  // Sulci coloured by id on grey, gyri in a light tone; the graph on top.
  std::vector<Rgb> colours(static_cast<std::size_t>(m.vertex_count()));
  for (int v = 0; v < m.vertex_count(); ++v) {
    colours[v] = seg.sulcus[v] > 0 ? label_colour(seg.sulcus[v]) : Rgb{225, 225, 225};
  }
  // Nodes are drawn at the sulcus vertex nearest to the centroid (the centroid of a fold
  // lies inside the brain), so the surface hides the nodes of the far side.
  render::GraphOverlay g;
  std::vector<double> best(seg.nodes.size(), std::numeric_limits<double>::infinity());
  g.nodes.assign(seg.nodes.size(), Eigen::Vector3d::Zero());
  for (int v = 0; v < m.vertex_count(); ++v) {
    const int s = seg.sulcus[v];
    if (s == 0) continue;
    const double d = (m.vertices[v] - seg.nodes[s - 1].centroid).squaredNorm();
    if (d < best[s - 1]) {
      best[s - 1] = d;
      g.nodes[s - 1] = m.vertices[v];
    }
  }
  for (const auto& e : seg.edges) g.edges.emplace_back(e.a - 1, e.b - 1);
  render::RenderOptions with_graph = o;
  with_graph.graph_through_surface = false;
  with_graph.occlusion_tolerance_mm = 3.0;
  with_graph.occluded_graph_opacity = 0.35;
  std::vector<render::Picture> wanted{render::Picture{colours, with_graph, &g}};
  if (classes_too) wanted.push_back(render::Picture{class_colours(seg.curvature), o, nullptr});
  const auto pictures =
      raster != nullptr ? raster->render(wanted) : render::render_pictures(m, picture_views(), wanted);
  write_png(picture_path(dir, k, "sulci"),
            framed_views(pictures[0], subject + ": level " + std::to_string(k) + ", sulci and the sulcus graph",
                         level_subtitle(m) + "; " + std::to_string(seg.nodes.size()) + " sulci (one colour each), " +
                             std::to_string(seg.edges.size()) + " graph edges; gyri light grey",
                         {}));
  if (classes_too)
    write_png(picture_path(dir, k, "classes"),
              framed_views(pictures[1], classes_title(subject, k), level_subtitle(m), classes_legend()));
}

// Writes `path` from `encoded` when it holds it, else the GIFTI `make()` returns.
template <typename Make>
void write_gifti_file(const fs::path& path, const EncodedFiles* encoded, Make make) {
  const auto it = encoded != nullptr ? encoded->find(path) : EncodedFiles::const_iterator{};
  if (encoded != nullptr && it != encoded->end()) {
    write_file_atomically(path, it->second);
  } else {
    mesh::write_gifti(path, make());
  }
}

// The sulcus and gyrus label files of level k.
void write_region_files(const OutputNames& names, std::size_t k, const segmentation::LevelSegmentation& seg,
                        const mesh::GiftiStructure& structure) {
  write_region_labels(names.sulci(k), seg.sulcus,
                      static_cast<int>(seg.nodes.size()), "sulcus", "sulcus id", structure);
  write_region_labels(names.gyri(k), seg.gyrus,
                      static_cast<int>(seg.gyrus_parent.size()) - 1, "gyrus", "gyrus id", structure);
}

void write_graph_files(const fs::path& dir, std::size_t k, const segmentation::LevelSegmentation& seg) {
  const std::string K = std::to_string(k);
  const auto graph = segmentation::make_graph(seg);
  write_file_atomically(dir / "graph" / ("level-" + K + ".graphml"), segmentation::to_graphml(graph));
  write_file_atomically(dir / "graph" / ("level-" + K + ".json"),
                        segmentation::to_json(graph, static_cast<int>(k)));
}

}  // namespace

RgbImage framed_views(const RgbImage& views, const std::string& title, const std::string& subtitle,
                      const std::vector<render::LegendEntry>& legend) {
  return render::with_header(render::with_view_names(views, picture_views(), kPictureWidth), title, subtitle, legend);
}

fs::path picture_path(const fs::path& dir, std::size_t k, const char* what) {
  return dir / "qc" / ("level-" + std::to_string(k) + "-" + what + ".png");
}

std::unique_ptr<LevelRaster> rasterise_level(std::shared_ptr<const hierarchy::HierarchyLevel> level) {
  const mesh::TriangleMesh& m = level->mesh;
  return std::make_unique<LevelRaster>(
      LevelRaster{std::move(level), render::Rasterisation(m, picture_views(), picture_options(m))});
}

// qc/level-K-classes.png, encoded: the Table 1 classes.
std::string encode_classes_picture(const LevelRaster& r, const curvature::Curvature& c, std::size_t k,
                                   const std::string& subject) {
  const render::Picture classes{class_colours(c), picture_options(r.level->mesh), nullptr};
  return encode_png(framed_views(r.raster.render({classes}).front(), classes_title(subject, k),
                                 level_subtitle(r.level->mesh), classes_legend()));
}

// Classes with the Table 1 names and colours.
mesh::GiftiFile classes_gifti(const curvature::Curvature& curvature, const mesh::GiftiStructure& structure) {
  mesh::GiftiFile classes;
  classes.metadata["generated_by"] = "brainmatch " + version();
  classes.labels.push_back({0, "unknown", {0, 0, 0, 0}});
  for (int c = 1; c <= 4; ++c) {
    const auto cls = static_cast<curvature::SurfaceClass>(c);
    const auto col = curvature::class_colour(cls);
    classes.labels.push_back({c, curvature::class_name(cls), rgba(col.r, col.g, col.b)});
  }
  std::vector<int> class_ids;
  class_ids.reserve(curvature.classes.size());
  for (auto c : curvature.classes) class_ids.push_back(static_cast<int>(c));
  classes.arrays.push_back(int_array(class_ids, "NIFTI_INTENT_LABEL", "curvature class (Table 1)"));
  mesh::set_structure(classes, structure);
  return classes;
}

mesh::GiftiFile shape_gifti(const curvature::Curvature& curvature, const mesh::GiftiStructure& structure) {
  mesh::GiftiFile shape;
  shape.metadata["generated_by"] = "brainmatch " + version();
  shape.arrays.push_back(float_array(curvature.mean, "mean curvature (1/mm), Meyer et al."));
  shape.arrays.push_back(float_array(curvature.gaussian, "Gaussian curvature (1/mm^2), Meyer et al."));
  shape.arrays.push_back(float_array(curvature.kdir_dot_normal, "Kdir . n (section 6.1)"));
  shape.arrays.push_back(float_array(curvature.angle_deficit, "angle deficit (rad, section 6.2)"));
  // Curvature values are noise-like: deflate saved 5-7 % of them (measured on Colin27) for
  // about a third of a second of the whole job, so they are stored uncompressed.
  for (auto& a : shape.arrays) {
    a.compress = false;
    add_display_range(a);
  }
  // Signs (curvature::Curvature): the normals point out of the brain, and a sphere of radius
  // r gets mean curvature +1/r and Gaussian curvature +1/r^2.
  shape.arrays[0].metadata["SignConvention"] =
      "positive where the surface is convex seen from outside (gyral crowns; a sphere of radius r: "
      "+1/r), negative where it is concave (sulcal fundi)";
  shape.arrays[1].metadata["SignConvention"] =
      "positive at elliptic vertices (bowl or dome), negative at hyperbolic (saddle) ones";
  shape.arrays[2].metadata["SignConvention"] =
      "the mean-curvature normal Kdir against the outward normal n: negative where convex";
  shape.arrays[3].metadata["SignConvention"] =
      "2 pi minus the angles around the vertex: positive at elliptic vertices, negative at hyperbolic ones";
  mesh::set_structure(shape, structure);
  return shape;
}


double write_segment_data(const fs::path& dir, const SegmentResult& r, const SegmentJobOptions& o,
                          const EncodedFiles* encoded, const LevelRasters* rasters) {
  Stopwatch watch;
  const auto& levels = r.segmentation.levels;
  // Every file of a level is a job of its own, on up to `threads` threads, the longest
  // (pictures, then the finest levels) first. Each job writes only its own file from its
  // level's data, so the bytes do not depend on the thread count or the scheduling.
  std::vector<std::function<void()>> jobs;
  const auto& surface = r.surface;
  const OutputNames names = output_names(dir, surface);
  for (std::size_t k = 0; k < levels.size() && o.pictures; ++k) {
    jobs.emplace_back([&, k] {
      try {
        const auto it = encoded != nullptr ? encoded->find(picture_path(dir, k, "classes"))
                                           : EncodedFiles::const_iterator{};
        const bool classes_done = encoded != nullptr && it != encoded->end();
        if (classes_done) write_file_atomically(it->first, it->second);
        const LevelRaster* kept = rasters != nullptr && k < rasters->size() ? (*rasters)[k].get() : nullptr;
        write_pictures(dir, k, surface.hierarchy.levels[k].mesh, levels[k], !classes_done,
                       kept != nullptr ? &kept->raster : nullptr, surface.subject);
      } catch (const std::exception& e) {
        throw IoError(std::string("qc pictures: ") + e.what());
      }
    });
  }
  jobs.emplace_back([&] { write_thickness_files(dir, surface); });  // the pial surface: the longest file
  jobs.emplace_back([&] { write_brain_mask_outputs(dir, r.surface); });
  for (std::size_t k = 0; k < levels.size(); ++k) {
    const auto& c = levels[k].curvature;
    jobs.emplace_back([&, k] {
      write_gifti_file(names.surface_level(k), encoded, [&] { return surface_level_gifti(surface, k); });
    });
    jobs.emplace_back([&, k] {
      write_gifti_file(names.curvature(k), encoded, [&] { return shape_gifti(c, surface.structure); });
    });
    jobs.emplace_back([&, k] {
      write_gifti_file(names.classes(k), encoded, [&] { return classes_gifti(c, surface.structure); });
    });
    jobs.emplace_back([&, k] { write_region_files(names, k, levels[k], surface.structure); });
    jobs.emplace_back([&, k] {
      write_gifti_file(names.ancestor(k), encoded, [&] { return ancestor_map_gifti(surface, k); });
    });
    jobs.emplace_back([&, k] { write_graph_files(dir, k, levels[k]); });
    if (k > 0) {
      // BIDS: a `den` entity needs its meaning (Density) in a sidecar; this one applies to
      // the level's three label files (curvclass, sulci, gyri) by inheritance.
      const auto& level = surface.hierarchy.levels[k];
      const json density = {
          {"Density", "level " + std::to_string(k) + " of brainmatch's multiresolution hierarchy (edge collapses " +
                          "of level 0): " + std::to_string(level.mesh.vertex_count()) + " vertices, " +
                          std::to_string(static_cast<int>(std::lround(100 * level.fraction))) +
                          " % of level 0 requested"}};
      jobs.emplace_back([&, k, density] { write_file_atomically(names.density_sidecar(k), density.dump(2) + "\n"); });
    }
  }
  run_jobs(jobs, o.surface.threads);
  json hierarchy_json = {{"levels", json::array()}};
  for (std::size_t k = 0; k < levels.size(); ++k) {
    json sulci = json::array();
    for (const auto& n : levels[k].nodes)
      sulci.push_back({{"id", n.id}, {"parent", n.parent}, {"area_mm2", n.area_mm2}});
    hierarchy_json["levels"].push_back({{"level", k},
                                        {"parent_level", k + 1 < levels.size() ? json(k + 1) : json(nullptr)},
                                        {"sulci", sulci}});
  }
  write_file_atomically(dir / "graph" / "hierarchy.json", hierarchy_json.dump(1) + "\n");
  return watch.seconds();
}

void write_segment_run_json(const fs::path& dir, const SegmentResult& r, const SegmentJobOptions& o,
                            const std::string& command_line, double write_seconds) {
  const auto& levels = r.segmentation.levels;
  json j = surface_run_json(r.surface, o.surface, command_line);
  j["options"]["majority_passes"] = o.segment.majority_passes;
  j["options"]["min_sulcus_area_mm2"] = o.segment.min_sulcus_area_mm2;
  j["options"]["graph_steps"] = o.segment.graph_steps;
  j["options"]["graph_gap_mm"] = o.segment.graph_gap_mm;
  j["options"]["smoothing_passes"] = o.segment.smoothing_passes;
  j["options"]["extension_mm"] = o.segment.extension_mm;
  j["options"]["merge_pass_depth_mm"] = o.segment.merge_pass_depth_mm;
  j["options"]["merge_touching_mm"] = o.segment.merge_touching_mm;
  j["options"]["min_sulcus_depth_mm"] = o.segment.min_sulcus_depth_mm;
  j["options"]["pictures"] = o.pictures;
  for (std::size_t k = 0; k < levels.size(); ++k) {
    j["levels"][k]["sulci"] = levels[k].nodes.size();
    j["levels"][k]["graph_edges"] = levels[k].edges.size();
    j["levels"][k]["gyri"] = levels[k].gyrus_parent.size() - 1;
  }
  j["counts"]["orphan_concave_vertices"] = r.segmentation.orphan_vertices;
  for (const auto& [name, s] : r.stage_seconds) {
    j["timings_seconds"][name] = s;
    j["timings_seconds"]["total"] = j["timings_seconds"]["total"].get<double>() + s;
  }
  j["timings_seconds"]["write_outputs"] = write_seconds;
  write_file_atomically(dir / "run.json", j.dump(2) + "\n");
}

void write_segment_files(const fs::path& dir, const SegmentResult& r, const SegmentJobOptions& o,
                         const std::string& command_line, const EncodedFiles* encoded,
                         const LevelRasters* rasters) {
  write_segment_run_json(dir, r, o, command_line, write_segment_data(dir, r, o, encoded, rasters));
}

void write_segment_outputs(const fs::path& dir, const SegmentResult& r, const SegmentJobOptions& o,
                           const std::string& command_line) {
  write_segment_files(dir, r, o, command_line, nullptr, nullptr);
}

}  // namespace brainmatch::pipeline
