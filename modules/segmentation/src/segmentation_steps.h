#pragma once
// Internal to the segmentation module: the steps segment_hierarchy() chains (region growing,
// merging, contour growing, node attributes), defined in segmentation.cpp.
#include <map>
#include <utility>
#include <vector>

#include "brainmatch/mesh/adjacency.h"
#include "brainmatch/segmentation/convex_hull.h"
#include "brainmatch/segmentation/segmentation.h"

namespace brainmatch::segmentation::detail {

// Area-weighted 1-ring averaging of a per-vertex field.
std::vector<double> smooth_field(std::vector<double> f, const std::vector<double>& area,
                                 const mesh::VertexAdjacency& adj, int passes);

// Members without a group take the group of a grouped member they reach through members
// within `reach_mm` of path length (breadth-first in vertex order: deterministic).
void extend_groups(const std::vector<char>& member, const mesh::TriangleMesh& m,
                   const mesh::VertexAdjacency& adj, double reach_mm, std::vector<int>& group);

// 1-ring majority filter: a vertex takes the value held by most of itself and its
// neighbours; ties keep the current value.
std::vector<char> majority_filter(std::vector<char> flag, const mesh::VertexAdjacency& adj, int passes);

// Connected regions of vertices with `member` set, growing only between vertices with the
// same `group` value; a region is kept when it holds a seed and enough area. Returns per
// vertex the region id (1-based, by decreasing area then lowest vertex) and each region's
// group (index 0 unused).
std::vector<int> grow_regions(const std::vector<char>& member, const std::vector<char>& seed,
                              const std::vector<int>& group, const std::vector<double>& area,
                              const mesh::VertexAdjacency& adj, double min_area,
                              std::vector<int>* region_group);

// Node attributes. Position, area, normal and shape are measured on the finest surface (the
// level-0 vertices `fine_sulcus` assigns to the sulcus, see segment_hierarchy), which the
// coarse mesh only approximates; the depth is the largest distance of those vertices below
// the convex hull.
std::vector<SulcusNode> describe_sulci(const mesh::TriangleMesh& m, const std::vector<int>& sulcus,
                                       const std::vector<int>& parent_of, int count,
                                       const mesh::TriangleMesh& fine, const curvature::Curvature& fine_c,
                                       const std::vector<int>& fine_sulcus,
                                       const std::vector<double>& fine_depth);

// Merges the sulci of each pair (union-find) and renumbers the ids by decreasing area, then
// lowest vertex index, as grow_regions numbers them. Returns the new sulcus count.
int merge_sulci(const std::vector<std::pair<int, int>>& pairs, const std::vector<double>& area,
                std::vector<int>* sulcus, int count);

// The level-0 vertices that realise the sulci of one level: a vertex belongs to the sulcus
// its level-0 sulcus descends from (`descendant`, 0 outside level-0 sulci), or, for a sulcus
// without any level-0 descendant, to the sulcus its representative at that level lies in
// (`ancestor`: the level's ancestor map) when it is outside every level-0 sulcus.
std::vector<int> fine_realisation(const std::vector<int>& descendant, const std::vector<int>& level_sulcus,
                                  const std::vector<int>& ancestor, int count);

// Depths below the hull of the level-0 vertices in a sulcus (`fine_sulcus` > 0), filled into
// the cache `depth` (-1: not yet measured) in one batch for the ones not measured yet.
void measure_depths(const mesh::TriangleMesh& fine, const ConvexHull& hull,
                    const std::vector<int>& fine_sulcus, std::vector<double>& depth);

// Sulcal basins at the coarsest level: sulci whose grown contours meet at a pass at least
// `min_pass_depth` below the convex hull are one fold (a branch that a saddle at its
// junction split off).
std::vector<std::pair<int, int>> deep_passes(const std::vector<SulcusEdge>& edges, double min_pass_depth);

// Lengths of the fronts along which regions touch directly: through the faces whose three
// vertices lie in regions of exactly two different ids, midpoint to midpoint of the two
// edges that cross from one region to the other. Keyed by (smaller id, larger id).
std::map<std::pair<int, int>, double> touching_fronts(const mesh::TriangleMesh& m,
                                                      const std::vector<int>& region);

// Contour growing (section 7): the contours of all sulci advance at once over the vertices
// outside sulci, nearest first by geodesic distance along mesh edges (Dijkstra; ties by
// vertex index, so deterministic). Each vertex records the sulcus that reached it, the
// distance and the number of rings (steps) on the way. Two sulci are related where their
// regions meet with at most `max_steps` steps and `max_gap_mm` of path between them.
std::vector<SulcusEdge> grow_contours(const mesh::TriangleMesh& m, const mesh::VertexAdjacency& adj,
                                      const std::vector<int>& sulcus, const ConvexHull& hull, int max_steps,
                                      double max_gap_mm);

}  // namespace brainmatch::segmentation::detail
