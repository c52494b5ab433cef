// The segmentation options and the steps segment_hierarchy() chains (segment_hierarchy.cpp).
#include "brainmatch/segmentation/segmentation.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <tuple>

#include "brainmatch/core/error.h"
#include "brainmatch/mesh/adjacency.h"
#include "brainmatch/segmentation/convex_hull.h"
#include "segmentation_steps.h"

namespace brainmatch::segmentation {

void SegmentOptions::validate() const {
  if (majority_passes < 0 || majority_passes > 20)
    throw InvalidInputError("--majority-passes must lie in 0..20");
  if (!(min_sulcus_area_mm2 >= 0) || !std::isfinite(min_sulcus_area_mm2)) {
    throw InvalidInputError("--min-sulcus-area must be a non-negative area in mm^2");
  }
  if (graph_steps < 1 || graph_steps > 1000) throw InvalidInputError("--graph-steps must lie in 1..1000");
  if (!(graph_gap_mm > 0) || !std::isfinite(graph_gap_mm))
    throw InvalidInputError("--graph-gap-mm must be a positive geodesic length in mm");
  if (!(extension_mm >= 0) || !std::isfinite(extension_mm))
    throw InvalidInputError("--extension-mm must be a non-negative length in mm");
  if (smoothing_passes < 0 || smoothing_passes > 100)
    throw InvalidInputError("--smoothing-passes must lie in 0..100");
  if (!(merge_pass_depth_mm >= 0) || !std::isfinite(merge_pass_depth_mm)) {
    throw InvalidInputError("--merge-pass-depth must be a non-negative depth in mm (0 disables merging)");
  }
  if (!(min_sulcus_depth_mm >= 0) || !std::isfinite(min_sulcus_depth_mm)) {
    throw InvalidInputError("--min-sulcus-depth must be a non-negative depth in mm (0 keeps every sulcus)");
  }
  if (!(merge_touching_mm >= 0) || !std::isfinite(merge_touching_mm)) {
    throw InvalidInputError("--merge-touching must be a non-negative length in mm (0 disables merging)");
  }
}

namespace detail {

// Area-weighted 1-ring averaging of a per-vertex field.
std::vector<double> smooth_field(std::vector<double> f, const std::vector<double>& area,
                                 const mesh::VertexAdjacency& adj, int passes) {
  std::vector<double> next(f.size());
  for (int p = 0; p < passes; ++p) {
    for (std::size_t v = 0; v < f.size(); ++v) {
      double sum = area[v] * f[v], weight = area[v];
      for (int i = adj.begin(static_cast<int>(v)); i < adj.end(static_cast<int>(v)); ++i) {
        sum += area[adj.indices[i]] * f[adj.indices[i]];
        weight += area[adj.indices[i]];
      }
      next[v] = weight > 0 ? sum / weight : f[v];
    }
    std::swap(f, next);
  }
  return f;
}

// Members without a group take the group of a grouped member they reach through members
// within `reach_mm` of path length (breadth-first in vertex order: deterministic).
void extend_groups(const std::vector<char>& member, const mesh::TriangleMesh& m,
                   const mesh::VertexAdjacency& adj, double reach_mm, std::vector<int>& group) {
  std::deque<int> queue;
  std::vector<double> travelled(member.size(), 0.0);
  for (int v = 0; v < static_cast<int>(member.size()); ++v) {
    if (member[v] && group[v] > 0) queue.push_back(v);
  }
  while (!queue.empty()) {
    const int v = queue.front();
    queue.pop_front();
    for (int i = adj.begin(v); i < adj.end(v); ++i) {
      const int w = adj.indices[i];
      if (!member[w] || group[w] != 0) continue;
      const double d = travelled[v] + (m.vertices[w] - m.vertices[v]).norm();
      if (d > reach_mm) continue;
      group[w] = group[v];
      travelled[w] = d;
      queue.push_back(w);
    }
  }
}

// 1-ring majority filter: a vertex takes the value held by most of itself and its
// neighbours; ties keep the current value.
std::vector<char> majority_filter(std::vector<char> flag, const mesh::VertexAdjacency& adj, int passes) {
  std::vector<char> next(flag.size());
  for (int p = 0; p < passes; ++p) {
    for (std::size_t v = 0; v < flag.size(); ++v) {
      int yes = flag[v] ? 1 : 0, total = 1;
      for (int i = adj.begin(static_cast<int>(v)); i < adj.end(static_cast<int>(v)); ++i) {
        yes += flag[adj.indices[i]] ? 1 : 0;
        ++total;
      }
      next[v] = 2 * yes > total ? 1 : (2 * yes < total ? 0 : flag[v]);
    }
    std::swap(flag, next);
  }
  return flag;
}

// Connected regions of vertices with `member` set, growing only between vertices with the
// same `group` value; a region is kept when it holds a seed and enough area. Returns per
// vertex the region id (1-based, by decreasing area then lowest vertex) and each region's
// group (index 0 unused).
std::vector<int> grow_regions(const std::vector<char>& member, const std::vector<char>& seed,
                              const std::vector<int>& group, const std::vector<double>& area,
                              const mesh::VertexAdjacency& adj, double min_area,
                              std::vector<int>* region_group) {
  const int n = static_cast<int>(member.size());
  std::vector<int> comp(static_cast<std::size_t>(n), -1);
  struct Comp {
    double area = 0;
    bool seeded = false;
    int first = 0;
    int group = 0;
  };
  std::vector<Comp> comps;
  std::vector<int> stack;
  for (int s = 0; s < n; ++s) {
    if (!member[s] || comp[s] >= 0) continue;
    const int id = static_cast<int>(comps.size());
    comps.push_back({0, false, s, group[s]});
    comp[s] = id;
    stack.assign(1, s);
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      comps[id].area += area[v];
      comps[id].seeded = comps[id].seeded || seed[v];
      for (int i = adj.begin(v); i < adj.end(v); ++i) {
        const int w = adj.indices[i];
        if (member[w] && comp[w] < 0 && group[w] == group[s]) {
          comp[w] = id;
          stack.push_back(w);
        }
      }
    }
  }
  std::vector<int> kept;
  for (int c = 0; c < static_cast<int>(comps.size()); ++c) {
    if (comps[c].seeded && comps[c].area >= min_area) kept.push_back(c);
  }
  std::sort(kept.begin(), kept.end(), [&](int a, int b) {
    if (comps[a].area != comps[b].area) return comps[a].area > comps[b].area;
    return comps[a].first < comps[b].first;
  });
  std::vector<int> id_of(comps.size(), 0);
  region_group->assign(kept.size() + 1, 0);
  for (std::size_t i = 0; i < kept.size(); ++i) {
    id_of[kept[i]] = static_cast<int>(i) + 1;
    (*region_group)[i + 1] = comps[kept[i]].group;
  }
  std::vector<int> out(static_cast<std::size_t>(n), 0);
  for (int v = 0; v < n; ++v) out[v] = comp[v] >= 0 ? id_of[comp[v]] : 0;
  return out;
}

// Node attributes. Position, area, normal and shape are measured on the finest surface (the
// level-0 vertices `fine_sulcus` assigns to the sulcus, see segment_hierarchy), which the
// coarse mesh only approximates; the depth is the largest distance of those vertices below
// the convex hull.
std::vector<SulcusNode> describe_sulci(const mesh::TriangleMesh& m, const std::vector<int>& sulcus,
                                       const std::vector<int>& parent_of, int count,
                                       const mesh::TriangleMesh& fine, const curvature::Curvature& fine_c,
                                       const std::vector<int>& fine_sulcus,
                                       const std::vector<double>& fine_depth) {
  std::vector<SulcusNode> nodes(static_cast<std::size_t>(count));
  std::vector<std::vector<int>> members(static_cast<std::size_t>(count)), fine_members(members.size());
  for (int v = 0; v < m.vertex_count(); ++v) {
    if (sulcus[v] > 0) members[sulcus[v] - 1].push_back(v);
  }
  for (int v = 0; v < fine.vertex_count(); ++v) {
    if (fine_sulcus[v] > 0) fine_members[fine_sulcus[v] - 1].push_back(v);
  }
  for (int s = 0; s < count; ++s) {
    SulcusNode& node = nodes[s];
    node.id = s + 1;
    node.parent = parent_of[s + 1];
    node.vertex_count = static_cast<int>(members[s].size());
    Eigen::Vector3d sum = Eigen::Vector3d::Zero(), nsum = Eigen::Vector3d::Zero();
    double a = 0;
    for (int v : fine_members[s]) {
      sum += fine_c.area[v] * fine.vertices[v];
      nsum += fine_c.area[v] * fine_c.normals[v];
      a += fine_c.area[v];
    }
    node.area_mm2 = a;
    node.centroid = a > 0 ? Eigen::Vector3d(sum / a) : Eigen::Vector3d::Zero();
    node.mean_normal = nsum.norm() > 0 ? Eigen::Vector3d(nsum.normalized()) : Eigen::Vector3d::Zero();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int v : fine_members[s]) {
      const Eigen::Vector3d d = fine.vertices[v] - node.centroid;
      cov += fine_c.area[v] * d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d axis = eig.eigenvectors().col(2);
    // Deterministic sign: largest absolute component positive.
    int big = 0;
    for (int k = 1; k < 3; ++k) big = std::abs(axis[k]) > std::abs(axis[big]) ? k : big;
    if (axis[big] < 0) axis = -axis;
    node.principal_direction = axis;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo, depth = 0;
    for (int v : fine_members[s]) {
      const double t = (fine.vertices[v] - node.centroid).dot(axis);
      lo = std::min(lo, t);
      hi = std::max(hi, t);
    }
    for (int v : fine_members[s]) depth = std::max(depth, fine_depth[v]);
    node.extent_mm = fine_members[s].empty() ? 0 : hi - lo;
    node.depth_mm = depth;
  }
  return nodes;
}

// Merges the sulci of each pair (union-find) and renumbers the ids by decreasing area, then
// lowest vertex index, as grow_regions numbers them. Returns the new sulcus count.
int merge_sulci(const std::vector<std::pair<int, int>>& pairs, const std::vector<double>& area,
                std::vector<int>* sulcus, int count) {
  std::vector<int> root(static_cast<std::size_t>(count) + 1);
  for (int i = 0; i <= count; ++i) root[i] = i;
  const auto find = [&](int x) {
    while (root[x] != x) x = root[x] = root[root[x]];
    return x;
  };
  bool merged = false;
  for (const auto& [pa, pb] : pairs) {
    const int a = find(pa), b = find(pb);
    if (a == b) continue;
    root[std::max(a, b)] = std::min(a, b);
    merged = true;
  }
  if (!merged) return count;
  const int n = static_cast<int>(sulcus->size());
  std::vector<double> group_area(static_cast<std::size_t>(count) + 1, 0.0);
  std::vector<int> first(static_cast<std::size_t>(count) + 1, n);
  for (int v = 0; v < n; ++v) {
    if ((*sulcus)[v] == 0) continue;
    const int g = find((*sulcus)[v]);
    group_area[g] += area[v];
    first[g] = std::min(first[g], v);
  }
  std::vector<int> groups;
  for (int g = 1; g <= count; ++g) {
    if (find(g) == g) groups.push_back(g);
  }
  std::sort(groups.begin(), groups.end(), [&](int a, int b) {
    return group_area[a] != group_area[b] ? group_area[a] > group_area[b] : first[a] < first[b];
  });
  std::vector<int> id_of(static_cast<std::size_t>(count) + 1, 0);
  for (std::size_t i = 0; i < groups.size(); ++i) id_of[groups[i]] = static_cast<int>(i) + 1;
  for (int v = 0; v < n; ++v) {
    if ((*sulcus)[v] > 0) (*sulcus)[v] = id_of[find((*sulcus)[v])];
  }
  return static_cast<int>(groups.size());
}

// The level-0 vertices that realise the sulci of one level: a vertex belongs to the sulcus
// its level-0 sulcus descends from (`descendant`, 0 outside level-0 sulci), or, for a sulcus
// without any level-0 descendant, to the sulcus its representative at that level lies in
// (`ancestor`: the level's ancestor map) when it is outside every level-0 sulcus.
std::vector<int> fine_realisation(const std::vector<int>& descendant, const std::vector<int>& level_sulcus,
                                  const std::vector<int>& ancestor, int count) {
  std::vector<char> has_descendants(static_cast<std::size_t>(count) + 1, 0);
  for (const int d : descendant) has_descendants[d] = 1;
  std::vector<int> out(descendant.size());
  for (std::size_t v = 0; v < descendant.size(); ++v) {
    const int a = level_sulcus[ancestor[v]];
    out[v] = descendant[v] > 0 ? descendant[v] : (has_descendants[a] ? 0 : a);
  }
  return out;
}

// Depths below the hull of the level-0 vertices in a sulcus (`fine_sulcus` > 0), filled into
// the cache `depth` (-1: not yet measured) in one batch for the ones not measured yet.
void measure_depths(const mesh::TriangleMesh& fine, const ConvexHull& hull,
                    const std::vector<int>& fine_sulcus, std::vector<double>& depth) {
  std::vector<int> missing;
  std::vector<Eigen::Vector3d> points;
  for (int v = 0; v < fine.vertex_count(); ++v) {
    if (fine_sulcus[v] > 0 && depth[v] < 0) {
      missing.push_back(v);
      points.push_back(fine.vertices[v]);
    }
  }
  const std::vector<double> found = hull.depths(points);
  for (std::size_t i = 0; i < missing.size(); ++i) depth[missing[i]] = found[i];
}

// Sulcal basins at the coarsest level: sulci whose grown contours meet at a pass at least
// `min_pass_depth` below the convex hull are one fold (a branch that a saddle at its
// junction split off).
std::vector<std::pair<int, int>> deep_passes(const std::vector<SulcusEdge>& edges, double min_pass_depth) {
  std::vector<std::pair<int, int>> pairs;
  for (const auto& e : edges) {
    if (e.pass_depth_mm >= min_pass_depth) pairs.emplace_back(e.a, e.b);
  }
  return pairs;
}

// Lengths of the fronts along which regions touch directly: through the faces whose three
// vertices lie in regions of exactly two different ids, midpoint to midpoint of the two
// edges that cross from one region to the other. Keyed by (smaller id, larger id).
std::map<std::pair<int, int>, double> touching_fronts(const mesh::TriangleMesh& m,
                                                      const std::vector<int>& region) {
  std::map<std::pair<int, int>, double> fronts;
  for (const auto& f : m.faces) {
    const int a = region[f[0]], b = region[f[1]], c = region[f[2]];
    if (a == 0 || b == 0 || c == 0 || (a == b && b == c)) continue;
    if (a != b && b != c && a != c) continue;
    int cross[2] = {0, 0}, count = 0;
    for (int k = 0; k < 3 && count < 2; ++k) {
      if (region[f[k]] != region[f[(k + 1) % 3]]) cross[count++] = k;
    }
    const auto mid = [&](int k) { return 0.5 * (m.vertices[f[k]] + m.vertices[f[(k + 1) % 3]]); };
    const std::pair<int, int> key = std::minmax(region[f[cross[0]]], region[f[(cross[0] + 1) % 3]]);
    fronts[key] += (mid(cross[0]) - mid(cross[1])).norm();
  }
  return fronts;
}

// Contour growing (section 7): the contours of all sulci advance at once over the vertices
// outside sulci, nearest first by geodesic distance along mesh edges (Dijkstra; ties by
// vertex index, so deterministic). Each vertex records the sulcus that reached it, the
// distance and the number of rings (steps) on the way. Two sulci are related where their
// regions meet with at most `max_steps` steps and `max_gap_mm` of path between them.
std::vector<SulcusEdge> grow_contours(const mesh::TriangleMesh& m, const mesh::VertexAdjacency& adj,
                                      const std::vector<int>& sulcus, const ConvexHull& hull, int max_steps,
                                      double max_gap_mm) {
  const int n = m.vertex_count();
  std::vector<int> owner(sulcus), steps(static_cast<std::size_t>(n), std::numeric_limits<int>::max());
  std::vector<double> dist(static_cast<std::size_t>(n), std::numeric_limits<double>::infinity());
  // Dijkstra by (steps, geodesic distance), ring by ring: every vertex of ring s + 1 is
  // reached from ring s, so each ring is complete once the previous one has been expanded.
  // A vertex keeps the lexicographically smallest (steps, distance) and, among equal ones,
  // the owner of the predecessor first in (distance, index) order, which is the predecessor a
  // priority queue ordered by (steps, distance, index) pops first; the rings are expanded in
  // vertex order for locality.
  std::vector<int> ring, next;
  std::vector<std::pair<double, int>> via(static_cast<std::size_t>(n));  // predecessor (distance, index)
  for (int v = 0; v < n; ++v) {
    if (owner[v] > 0) {
      dist[v] = 0;
      steps[v] = 0;
      ring.push_back(v);
    }
  }
  for (int st = 0; st < max_steps && !ring.empty(); ++st) {
    next.clear();
    const int ns = st + 1;
    for (const int v : ring) {
      const double d = dist[v];
      for (int i = adj.begin(v); i < adj.end(v); ++i) {
        const int w = adj.indices[i];
        if (sulcus[w] > 0 || steps[w] < ns) continue;
        const double nd = d + (m.vertices[w] - m.vertices[v]).norm();
        if (nd > max_gap_mm) continue;
        const std::pair<double, int> from{d, v};
        if (steps[w] > ns) {
          next.push_back(w);
        } else if (!(nd < dist[w] || (nd == dist[w] && from < via[w]))) {
          continue;
        }
        steps[w] = ns;
        dist[w] = nd;
        owner[w] = owner[v];
        via[w] = from;
      }
    }
    std::sort(next.begin(), next.end());
    std::swap(ring, next);
  }
  std::map<std::pair<int, int>, SulcusEdge> edges;
  auto meets = [&](int a, int b) {
    return owner[a] > 0 && owner[b] > 0 && owner[a] != owner[b] && steps[a] + steps[b] <= max_steps &&
           dist[a] + dist[b] + (m.vertices[a] - m.vertices[b]).norm() <= max_gap_mm;
  };
  // Depth below the hull of the vertices where two regions meet, in one batch.
  std::vector<int> front;
  for (int v = 0; v < n; ++v) {
    for (int i = adj.begin(v); i < adj.end(v); ++i) {
      if (meets(v, adj.indices[i])) {
        front.push_back(v);
        break;
      }
    }
  }
  std::vector<Eigen::Vector3d> front_points;
  front_points.reserve(front.size());
  for (const int v : front) front_points.push_back(m.vertices[v]);
  const std::vector<double> front_depth = hull.depths(front_points);
  std::vector<double> depth_of(static_cast<std::size_t>(n), 0.0);
  for (std::size_t i = 0; i < front.size(); ++i) depth_of[front[i]] = front_depth[i];
  const auto depth = [&](int v) { return depth_of[v]; };
  for (int v = 0; v < n; ++v) {
    for (int i = adj.begin(v); i < adj.end(v); ++i) {
      const int w = adj.indices[i];
      if (w < v || !meets(v, w)) continue;
      const std::pair<int, int> key = std::minmax(owner[v], owner[w]);
      const int s = steps[v] + steps[w];
      const double gap = dist[v] + dist[w] + (m.vertices[v] - m.vertices[w]).norm();
      auto it = edges.find(key);
      if (it == edges.end()) {
        edges[key] = SulcusEdge{key.first, key.second, s, gap, 0.0, std::min(depth(v), depth(w))};
      } else {
        it->second.pass_depth_mm = std::max(it->second.pass_depth_mm, std::min(depth(v), depth(w)));
        it->second.steps = std::min(it->second.steps, s);
        it->second.gap_mm = std::min(it->second.gap_mm, gap);
      }
    }
  }
  // The contact front runs through the faces with two crossing edges, midpoint to midpoint.
  for (const auto& f : m.faces) {
    int cross[3], count = 0;
    for (int k = 0; k < 3; ++k) {
      if (meets(f[k], f[(k + 1) % 3])) cross[count++] = k;
    }
    if (count != 2) continue;
    const auto mid = [&](int k) { return 0.5 * (m.vertices[f[k]] + m.vertices[f[(k + 1) % 3]]); };
    const std::pair<int, int> key = std::minmax(owner[f[cross[0]]], owner[f[(cross[0] + 1) % 3]]);
    const auto it = edges.find(key);
    if (it != edges.end()) it->second.contact_length_mm += (mid(cross[0]) - mid(cross[1])).norm();
  }
  std::vector<SulcusEdge> out;
  out.reserve(edges.size());
  for (const auto& [key, e] : edges) out.push_back(e);
  return out;
}

}  // namespace detail

}  // namespace brainmatch::segmentation
