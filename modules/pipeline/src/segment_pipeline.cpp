#include "brainmatch/pipeline/segment_pipeline.h"

#include <chrono>
#include <condition_variable>
#include <exception>
#include <fstream>
#include <functional>
#include <future>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <utility>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/core/png.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/curvature/curvature.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/render/render.h"
#include "brainmatch/segmentation/graph.h"
#include "gifti_arrays.h"
#include "run_json.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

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

std::array<float, 4> rgba(std::uint8_t r, std::uint8_t g, std::uint8_t b, float alpha = 1.0f) {
  return {r / 255.0f, g / 255.0f, b / 255.0f, alpha};
}

void write_region_labels(const fs::path& path, const std::vector<int>& region, int count,
                         const std::string& prefix, const std::string& name) {
  mesh::GiftiFile f;
  f.metadata["generated_by"] = "brainmatch " + version();
  f.labels.push_back({0, "none", {0.8f, 0.8f, 0.8f, 0.0f}});
  for (int i = 1; i <= count; ++i) {
    const auto c = render::label_colour(i);
    f.labels.push_back({i, prefix + "-" + std::to_string(i), rgba(c.r, c.g, c.b)});
  }
  f.arrays.push_back(int_array(region, "NIFTI_INTENT_LABEL", name));
  mesh::write_gifti(path, f);
}

std::vector<render::Rgb> class_colours(const curvature::Curvature& c) {
  std::vector<render::Rgb> out;
  out.reserve(c.classes.size());
  for (auto cls : c.classes) {
    const auto col = curvature::class_colour(cls);
    out.push_back({col[0], col[1], col[2]});
  }
  return out;
}

const std::vector<render::View>& picture_views() {
  static const std::vector<render::View> views{render::View::kLeft, render::View::kRight, render::View::kTop};
  return views;
}

render::RenderOptions picture_options(const mesh::TriangleMesh& m) {
  render::RenderOptions o;
  o.width = 640;
  o.height = 520;
  // Dense levels have sub-pixel triangles already; supersampling them only costs time.
  o.supersample = m.vertex_count() > 100000 ? 1 : 2;
  return o;
}

fs::path picture_path(const fs::path& dir, std::size_t k, const char* what) {
  return dir / "qc" / ("level-" + std::to_string(k) + "-" + what + ".png");
}

// A level's surface rasterised for its pictures, kept with the level it refers to: the
// classes picture is drawn from it as soon as the level is built, the sulci picture once the
// segmentation is done.
struct LevelRaster {
  std::shared_ptr<const hierarchy::HierarchyLevel> level;
  render::Rasterisation raster;
};
using LevelRasters = std::vector<std::unique_ptr<LevelRaster>>;  // per level; null: none kept

std::unique_ptr<LevelRaster> rasterise_level(std::shared_ptr<const hierarchy::HierarchyLevel> level) {
  const mesh::TriangleMesh& m = level->mesh;
  return std::make_unique<LevelRaster>(
      LevelRaster{std::move(level), render::Rasterisation(m, picture_views(), picture_options(m))});
}

// qc/level-K-classes.png, encoded: the Table 1 classes.
std::string encode_classes_picture(const LevelRaster& r, const curvature::Curvature& c) {
  const render::Picture classes{class_colours(c), picture_options(r.level->mesh), nullptr};
  return encode_png(r.raster.render({classes}).front());
}

// The sulci picture of level k (and its classes picture unless `classes_too` is false): one
// rasterisation per view (`raster` when given, which must be of `m`), shaded per picture (the
// same bytes as rendering each alone).
void write_pictures(const fs::path& dir, std::size_t k, const mesh::TriangleMesh& m,
                    const segmentation::LevelSegmentation& seg, bool classes_too,
                    const render::Rasterisation* raster) {
  const render::RenderOptions o = picture_options(m);
  // Sulci coloured by id on grey, gyri in a light tone; the graph on top.
  std::vector<render::Rgb> colours(static_cast<std::size_t>(m.vertex_count()));
  for (int v = 0; v < m.vertex_count(); ++v) {
    colours[v] = seg.sulcus[v] > 0 ? render::label_colour(seg.sulcus[v]) : render::Rgb{225, 225, 225};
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
  write_png(picture_path(dir, k, "sulci"), pictures[0]);
  if (classes_too) write_png(picture_path(dir, k, "classes"), pictures[1]);
}

// Already encoded output files (path -> bytes), written as they are.
using EncodedFiles = std::map<fs::path, std::string>;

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

fs::path classes_path(const fs::path& dir, std::size_t k) {
  return dir / "label" / ("level-" + std::to_string(k) + ".classes.label.gii");
}

fs::path shape_path(const fs::path& dir, std::size_t k) {
  return dir / "shape" / ("level-" + std::to_string(k) + ".curv.shape.gii");
}

// Classes with the Table 1 names and colours.
mesh::GiftiFile classes_gifti(const curvature::Curvature& curvature) {
  mesh::GiftiFile classes;
  classes.metadata["generated_by"] = "brainmatch " + version();
  classes.labels.push_back({0, "unknown", {0, 0, 0, 0}});
  for (int c = 1; c <= 4; ++c) {
    const auto cls = static_cast<curvature::SurfaceClass>(c);
    const auto col = curvature::class_colour(cls);
    classes.labels.push_back({c, curvature::class_name(cls), rgba(col[0], col[1], col[2])});
  }
  std::vector<int> class_ids;
  class_ids.reserve(curvature.classes.size());
  for (auto c : curvature.classes) class_ids.push_back(static_cast<int>(c));
  classes.arrays.push_back(int_array(class_ids, "NIFTI_INTENT_LABEL", "curvature class (Table 1)"));
  return classes;
}

mesh::GiftiFile shape_gifti(const curvature::Curvature& curvature) {
  mesh::GiftiFile shape;
  shape.metadata["generated_by"] = "brainmatch " + version();
  shape.arrays.push_back(float_array(curvature.mean, "mean curvature (1/mm), Meyer et al."));
  shape.arrays.push_back(float_array(curvature.gaussian, "Gaussian curvature (1/mm^2), Meyer et al."));
  shape.arrays.push_back(float_array(curvature.kdir_dot_normal, "Kdir . n (section 6.1)"));
  shape.arrays.push_back(float_array(curvature.angle_deficit, "angle deficit (rad, section 6.2)"));
  // Curvature values are noise-like: deflate saved 5-7 % of them (measured on Colin27) for
  // about a third of a second of the whole job, so they are stored uncompressed.
  for (auto& a : shape.arrays) a.compress = false;
  return shape;
}

// The sulcus and gyrus label files of level k.
void write_region_files(const fs::path& dir, std::size_t k, const segmentation::LevelSegmentation& seg) {
  const std::string K = std::to_string(k);
  write_region_labels(dir / "label" / ("level-" + K + ".sulci.label.gii"), seg.sulcus,
                      static_cast<int>(seg.nodes.size()), "sulcus", "sulcus id");
  write_region_labels(dir / "label" / ("level-" + K + ".gyri.label.gii"), seg.gyrus,
                      static_cast<int>(seg.gyrus_parent.size()) - 1, "gyrus", "gyrus id");
}

void write_graph_files(const fs::path& dir, std::size_t k, const segmentation::LevelSegmentation& seg) {
  const std::string K = std::to_string(k);
  const auto graph = segmentation::make_graph(seg);
  write_file_atomically(dir / "graph" / ("level-" + K + ".graphml"), segmentation::to_graphml(graph));
  write_file_atomically(dir / "graph" / ("level-" + K + ".json"),
                        segmentation::to_json(graph, static_cast<int>(k)));
}

}  // namespace

namespace {

// write_segment_outputs(); the files `encoded` (when not null) holds are written as they are.
void write_segment_files(const fs::path& dir, const SegmentResult& r, const SegmentJobOptions& o,
                         const std::string& command_line, const EncodedFiles* encoded,
                         const LevelRasters* rasters) {
  Stopwatch watch;
  const auto& levels = r.segmentation.levels;
  // Every file of a level is a job of its own, on up to `threads` threads, the longest
  // (pictures, then the finest levels) first. Each job writes only its own file from its
  // level's data, so the bytes do not depend on the thread count or the scheduling.
  std::vector<std::function<void()>> jobs;
  const auto& surface = r.surface;
  for (std::size_t k = 0; k < levels.size() && o.pictures; ++k) {
    jobs.emplace_back([&, k] {
      try {
        const auto it = encoded != nullptr ? encoded->find(picture_path(dir, k, "classes"))
                                           : EncodedFiles::const_iterator{};
        const bool classes_done = encoded != nullptr && it != encoded->end();
        if (classes_done) write_file_atomically(it->first, it->second);
        const LevelRaster* kept = rasters != nullptr && k < rasters->size() ? (*rasters)[k].get() : nullptr;
        write_pictures(dir, k, surface.hierarchy.levels[k].mesh, levels[k], !classes_done,
                       kept != nullptr ? &kept->raster : nullptr);
      } catch (const std::exception& e) {
        throw IoError(std::string("qc pictures: ") + e.what());
      }
    });
  }
  for (std::size_t k = 0; k < levels.size(); ++k) {
    const auto& c = levels[k].curvature;
    jobs.emplace_back([&, k] {
      write_gifti_file(surface_level_path(dir, k), encoded, [&] { return surface_level_gifti(surface, k); });
    });
    jobs.emplace_back(
        [&, k] { write_gifti_file(shape_path(dir, k), encoded, [&] { return shape_gifti(c); }); });
    jobs.emplace_back(
        [&, k] { write_gifti_file(classes_path(dir, k), encoded, [&] { return classes_gifti(c); }); });
    jobs.emplace_back([&, k] { write_region_files(dir, k, levels[k]); });
    jobs.emplace_back([&, k] {
      write_gifti_file(ancestor_map_path(dir, k), encoded, [&] { return ancestor_map_gifti(surface, k); });
    });
    jobs.emplace_back([&, k] { write_graph_files(dir, k, levels[k]); });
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
  write_brain_mask_outputs(dir, r.surface);
  const double write_seconds = watch.seconds();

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

}  // namespace

void write_segment_outputs(const fs::path& dir, const SegmentResult& r, const SegmentJobOptions& o,
                           const std::string& command_line) {
  write_segment_files(dir, r, o, command_line, nullptr, nullptr);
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

int stored_levels(const fs::path& dir) {
  int k = 0;
  while (fs::exists(dir / "surf" / ("level-" + std::to_string(k) + ".surf.gii"))) ++k;
  return k;
}

StoredLevel load_stored_level(const fs::path& dir, int k, const std::string& remedy) {
  const std::string K = std::to_string(k);
  StoredLevel out;
  const fs::path surf = dir / "surf" / ("level-" + K + ".surf.gii");
  if (!fs::exists(surf)) throw InvalidInputError(surf.string() + ": missing; " + remedy);
  out.mesh = mesh::gifti_to_surface(mesh::read_gifti(surf), surf);
  auto& level = out.level;
  level.curvature = curvature::compute_curvature(out.mesh);
  const fs::path spath = dir / "label" / ("level-" + K + ".sulci.label.gii");
  if (!fs::exists(spath)) throw InvalidInputError(spath.string() + ": missing; " + remedy);
  const auto sf = mesh::read_gifti(spath);
  if (sf.arrays.empty() || sf.arrays[0].is_float || sf.arrays[0].ints.size() != out.mesh.vertices.size())
    throw InvalidInputError(spath.string() + ": does not hold one sulcus id per vertex of " + surf.string() +
                            "; " + remedy);
  level.sulcus.assign(sf.arrays[0].ints.begin(), sf.arrays[0].ints.end());
  const fs::path gpath = dir / "graph" / ("level-" + K + ".json");
  std::ifstream in(gpath, std::ios::binary);
  if (!in) throw InvalidInputError(gpath.string() + ": the sulcus graph is missing; " + remedy);
  json g;
  try {
    g = json::parse(in);
    const auto vec = [](const json& v) {
      return Eigen::Vector3d(v.at(0).get<double>(), v.at(1).get<double>(), v.at(2).get<double>());
    };
    for (const auto& n : g.at("nodes")) {
      segmentation::SulcusNode node;
      node.id = n.at("id");
      node.centroid = vec(n.at("centroid"));
      node.area_mm2 = n.at("area_mm2");
      node.vertex_count = n.at("vertex_count");
      node.mean_normal = vec(n.at("mean_normal"));
      node.principal_direction = vec(n.at("principal_direction"));
      node.extent_mm = n.at("extent_mm");
      node.depth_mm = n.at("depth_mm");
      node.parent = n.at("parent");
      if (node.id != static_cast<int>(level.nodes.size()) + 1)
        throw InvalidInputError(gpath.string() + ": sulcus ids are not 1..N in order; " + remedy);
      level.nodes.push_back(node);
    }
    for (const auto& e : g.at("edges")) {
      segmentation::SulcusEdge edge;
      edge.a = e.at("source");
      edge.b = e.at("target");
      edge.steps = e.at("steps");
      level.edges.push_back(edge);
    }
  } catch (const json::exception& e) {
    throw InvalidInputError(gpath.string() + ": not a brainmatch sulcus graph (" + e.what() + "); " + remedy);
  }
  return out;
}

}  // namespace brainmatch::pipeline
