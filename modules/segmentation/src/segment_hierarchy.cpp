// segment_hierarchy(): the level pass (coarsest level first, each finer level under its
// parents), the coarsest-level correction by the finest level, then the node attributes.
#include <algorithm>
#include <functional>
#include <utility>
#include <vector>

#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/segmentation/segmentation.h"
#include "segmentation_steps.h"

namespace brainmatch::segmentation {

namespace {

using namespace detail;

// What the passes over the levels share: the hierarchy, the options, the depth reference
// and every level's adjacency; `out` and `orphans` (per level) are filled level by level.
struct LevelPass {
  const hierarchy::SurfaceHierarchy& h;
  const SegmentOptions& options;
  const ConvexHull& hull;
  const std::vector<mesh::VertexAdjacency>& adjacency;
  HierarchicalSegmentation& out;
  std::vector<long long>& orphans;
};

// Segments level k under the coarser level's regions; `gyri` false keeps the gyri (a re-run
// after the coarsest-level correction, which does not touch them).
void segment_level(const LevelPass& p, int k, bool gyri) {
  const auto& h = p.h;
  const auto& options = p.options;
  const auto& hull = p.hull;
  auto& out = p.out;
  auto& orphans = p.orphans;
  const int levels = static_cast<int>(h.levels.size());
  orphans[k] = 0;
  const auto& m = h.levels[k].mesh;
  const int n = m.vertex_count();
  LevelSegmentation& seg = out.levels[k];
  const auto& adj = p.adjacency[k];
  std::vector<char> concave(static_cast<std::size_t>(n));
  const std::vector<double> mean =
      smooth_field(seg.curvature.mean, seg.curvature.area, adj, options.smoothing_passes);
  for (int v = 0; v < n; ++v) concave[v] = mean[v] < 0 ? 1 : 0;
  concave = majority_filter(concave, adj, options.majority_passes);
  std::vector<char> convex(concave.size()), sulcal_seed(concave.size()), gyral_seed(concave.size());
  for (int v = 0; v < n; ++v) {
    convex[v] = concave[v] ? 0 : 1;
    sulcal_seed[v] = concave[v] && seg.curvature.classes[v] == curvature::SurfaceClass::kConcaveElliptic;
    gyral_seed[v] = convex[v] && seg.curvature.classes[v] == curvature::SurfaceClass::kConvexElliptic;
  }
  // Parents: the region of each vertex's representative at the next coarser level.
  std::vector<int> sulcus_group(static_cast<std::size_t>(n), 0),
      gyrus_group(static_cast<std::size_t>(n), 0);
  if (k + 1 < levels) {
    const auto& coarse = out.levels[k + 1];
    for (int v = 0; v < n; ++v) {
      const int r = h.map_vertex(k, v, k + 1);
      sulcus_group[v] = coarse.sulcus[r];
      gyrus_group[v] = coarse.gyrus[r];
    }
    // A concave vertex whose representative is outside every coarse sulcus joins the
    // parent of the concave region it touches (breadth-first through concave vertices, so
    // a sulcus reaches the shallow ends the coarse level smoothed away); those reached
    // from no parent are orphans.
    extend_groups(concave, m, adj, options.extension_mm, sulcus_group);
    if (gyri) extend_groups(convex, m, adj, options.extension_mm, gyrus_group);
    for (int v = 0; v < n; ++v) {
      if (concave[v] && sulcus_group[v] == 0) {
        concave[v] = 0;  // orphan: no coarse sulcus above it
        sulcal_seed[v] = 0;
      }
      if (convex[v] && gyrus_group[v] == 0) {
        convex[v] = 0;
        gyral_seed[v] = 0;
      }
    }
  } else {
    std::fill(sulcus_group.begin(), sulcus_group.end(), 1);
    std::fill(gyrus_group.begin(), gyrus_group.end(), 1);
  }
  std::vector<int> sulcus_parent, gyrus_parent;
  seg.sulcus = grow_regions(concave, sulcal_seed, sulcus_group, seg.curvature.area, adj,
                            options.min_sulcus_area_mm2, &sulcus_parent);
  if (gyri) {
    seg.gyrus = grow_regions(convex, gyral_seed, gyrus_group, seg.curvature.area, adj,
                             options.min_sulcus_area_mm2, &gyrus_parent);
  }
  if (k + 1 == levels) {
    std::fill(sulcus_parent.begin(), sulcus_parent.end(), 0);
    std::fill(gyrus_parent.begin(), gyrus_parent.end(), 0);
  }
  // Orphans: concave fine regions that were not allowed a parent.
  if (k + 1 < levels) {
    for (int v = 0; v < n; ++v) {
      if (curvature::is_concave(seg.curvature.classes[v]) && sulcus_group[v] == 0) ++orphans[k];
    }
  }
  if (gyri) seg.gyrus_parent = gyrus_parent;
  seg.nodes.assign(sulcus_parent.size() - 1, SulcusNode{});
  for (std::size_t i = 1; i < sulcus_parent.size(); ++i) seg.nodes[i - 1].parent = sulcus_parent[i];
  if (k + 1 < levels) return;  // finer levels' edges: once the parents are final (below)
  seg.edges = grow_contours(m, adj, seg.sulcus, hull, options.graph_steps, options.graph_gap_mm);
  if (options.merge_pass_depth_mm > 0) {
    const int count = static_cast<int>(sulcus_parent.size()) - 1;
    const int merged = merge_sulci(deep_passes(seg.edges, options.merge_pass_depth_mm), seg.curvature.area,
                                   &seg.sulcus, count);
    if (merged != count) {
      seg.nodes.assign(static_cast<std::size_t>(merged), SulcusNode{});
      seg.edges = grow_contours(m, adj, seg.sulcus, hull, options.graph_steps, options.graph_gap_mm);
    }
  }
}

// Two corrections of the coarsest level by what the finest level shows; true when the
// coarsest sulci changed, so that the finer levels are to be segmented again under the
// corrected parents (once):
// - coarse splits: two coarsest sulci whose level-0 descendants touch directly along a
//   front of at least `merge_touching_mm` are one fold the coarse mesh was too sparse to
//   keep connected (a narrow branch near its junction); they are merged;
// - dimples: a coarsest sulcus (after merging) whose level-0 descendants lie everywhere
//   less than `min_sulcus_depth_mm` below the convex hull is not a fold; it is dropped.
// `fine_depth` caches the level-0 depths below the hull (-1: not measured yet).
bool correct_coarsest(const LevelPass& p, std::vector<double>& fine_depth) {
  const auto& h = p.h;
  const auto& options = p.options;
  const auto& hull = p.hull;
  const auto& adjacency = p.adjacency;
  auto& out = p.out;
  const int levels = static_cast<int>(h.levels.size());
  const auto& fine = h.levels[0].mesh;
  const int nf = fine.vertex_count();
  std::vector<int> root(out.levels[0].sulcus);
  for (int k = 0; k + 1 < levels; ++k) {
    std::vector<int> up(out.levels[k].nodes.size() + 1, 0);
    for (std::size_t i = 0; i < out.levels[k].nodes.size(); ++i) up[i + 1] = out.levels[k].nodes[i].parent;
    for (int& r : root) r = up[r];
  }
  auto& top = out.levels[levels - 1];
  const int count = static_cast<int>(top.nodes.size());
  std::vector<std::pair<int, int>> pairs;
  if (options.merge_touching_mm > 0) {
    for (const auto& [key, length] : touching_fronts(fine, root)) {
      if (length >= options.merge_touching_mm) pairs.push_back(key);
    }
  }
  // Measured as the node depths are (describe_sulci).
  const std::vector<int> realised =
      fine_realisation(root, top.sulcus, h.levels[levels - 1].ancestor, count);
  measure_depths(fine, hull, realised, fine_depth);
  std::vector<double> deepest(static_cast<std::size_t>(count) + 1, 0.0);
  for (int v = 0; v < nf; ++v) {
    if (realised[v] > 0) deepest[realised[v]] = std::max(deepest[realised[v]], fine_depth[v]);
  }
  const std::vector<int> before(top.sulcus);
  const int merged = pairs.empty() ? count : merge_sulci(pairs, top.curvature.area, &top.sulcus, count);
  std::vector<double> group_depth(static_cast<std::size_t>(merged) + 1, 0.0);
  for (std::size_t v = 0; v < before.size(); ++v) {
    if (before[v] > 0)
      group_depth[top.sulcus[v]] = std::max(group_depth[top.sulcus[v]], deepest[before[v]]);
  }
  std::vector<int> id_of(static_cast<std::size_t>(merged) + 1, 0);
  int kept = 0;
  for (int g = 1; g <= merged; ++g) {
    id_of[g] = group_depth[g] < options.min_sulcus_depth_mm ? 0 : ++kept;
  }
  if (kept != count) {
    for (int& t : top.sulcus) t = id_of[t];
    top.nodes.assign(static_cast<std::size_t>(kept), SulcusNode{});
    top.edges = grow_contours(h.levels[levels - 1].mesh, adjacency[levels - 1], top.sulcus, hull,
                              options.graph_steps, options.graph_gap_mm);
    return true;
  }
  return false;
}

// Node attributes, measured on the finest surface: a level-0 vertex belongs to sulcus S of
// level K when the level-0 sulcus it lies in descends from S. The finest level resolves
// the fold best: a coarse region also covers the rim its collapsed edges blur over (on
// 2 mm phantoms that moved coarse centroids by 4-5 mm). Only a sulcus with no level-0
// descendant is measured through the ancestry map (the level-0 vertices whose
// representative at level K lies in it).
void describe_levels(const LevelPass& p, std::vector<double>& fine_depth) {
  const auto& h = p.h;
  const auto& hull = p.hull;
  auto& out = p.out;
  const int levels = static_cast<int>(h.levels.size());
  const auto& fine = h.levels[0].mesh;
  const int nf = fine.vertex_count();
  std::vector<int> descendant(out.levels[0].sulcus);
  for (int k = 0; k < levels; ++k) {
    auto& seg = out.levels[k];
    if (k > 0) {
      const auto& finer = out.levels[k - 1];
      for (int v = 0; v < nf; ++v)
        descendant[v] = descendant[v] > 0 ? finer.nodes[descendant[v] - 1].parent : 0;
    }
    const std::vector<int> fine_sulcus =
        fine_realisation(descendant, seg.sulcus, h.levels[k].ancestor, static_cast<int>(seg.nodes.size()));
    measure_depths(fine, hull, fine_sulcus, fine_depth);
    std::vector<int> parent_of(seg.nodes.size() + 1, 0);
    for (std::size_t i = 0; i < seg.nodes.size(); ++i) parent_of[i + 1] = seg.nodes[i].parent;
    seg.nodes = describe_sulci(h.levels[k].mesh, seg.sulcus, parent_of, static_cast<int>(seg.nodes.size()),
                               fine, out.levels[0].curvature, fine_sulcus, fine_depth);
  }
}

}  // namespace

HierarchicalSegmentation segment_hierarchy(const hierarchy::SurfaceHierarchy& h,
                                           const SegmentOptions& options,
                                           std::vector<curvature::Curvature> curvatures, int threads) {
  options.validate();
  const int levels = static_cast<int>(h.levels.size());
  HierarchicalSegmentation out;
  out.levels.resize(static_cast<std::size_t>(levels));
  if (!curvatures.empty() && curvatures.size() != h.levels.size()) {
    throw InvalidInputError("segment_hierarchy: give the curvature of every level or of none");
  }
  const auto& fine = h.levels[0].mesh;
  // Depth reference: the convex hull of the coarsest level's vertices (fewer facets than the
  // finest level's hull and within the vertex displacement of the collapses of it).
  ConvexHull hull;
  std::vector<long long> orphans(static_cast<std::size_t>(levels), 0);
  std::vector<mesh::VertexAdjacency> adjacency(static_cast<std::size_t>(levels));
  {
    std::vector<std::function<void()>> jobs;  // the finest level's first: the largest
    for (int k = 0; k < levels; ++k) {
      jobs.emplace_back([&, k] {
        out.levels[k].curvature =
            curvatures.empty() ? curvature::compute_curvature(h.levels[k].mesh) : std::move(curvatures[k]);
      });
      jobs.emplace_back([&, k] { adjacency[k] = mesh::build_adjacency(h.levels[k].mesh); });
    }
    jobs.emplace_back([&] { hull = convex_hull(h.levels.back().mesh.vertices); });
    run_jobs(jobs, threads);
  }
  const LevelPass pass{h, options, hull, adjacency, out, orphans};
  for (int k = levels - 1; k >= 0; --k) segment_level(pass, k, true);
  const int nf = fine.vertex_count();
  std::vector<double> fine_depth(static_cast<std::size_t>(nf), -1.0);  // below the hull, where needed
  if (levels > 1 && (options.merge_touching_mm > 0 || options.min_sulcus_depth_mm > 0) &&
      correct_coarsest(pass, fine_depth)) {
    for (int k = levels - 2; k >= 0; --k) segment_level(pass, k, false);
  }
  {
    std::vector<std::function<void()>> jobs;
    for (int k = 0; k + 1 < levels; ++k)
      jobs.emplace_back([&, k] {
        out.levels[k].edges = grow_contours(h.levels[k].mesh, adjacency[k], out.levels[k].sulcus, hull,
                                            options.graph_steps, options.graph_gap_mm);
      });
    run_jobs(jobs, threads);
  }
  for (const long long o : orphans) out.orphan_vertices += o;
  describe_levels(pass, fine_depth);
  return out;
}

}  // namespace brainmatch::segmentation
