#pragma once
#include <functional>
//! \file Multiresolution surface hierarchy by edge collapses (paper, section 5).
#include <vector>

#include "brainmatch/mesh/triangle_mesh.h"

namespace brainmatch::hierarchy {

//! The smallest vertex fraction of a level (0.1 %).
constexpr double kMinLevelFraction = 0.001;

//! Options for build_hierarchy().
struct HierarchyOptions {
  //! Vertex fractions of the levels, finest first, strictly decreasing, in
  //! [kMinLevelFraction, 1]; the first is normally 1 (the input itself).
  std::vector<double> fractions{1.0, 0.5, 0.2, 0.08};
  //! Largest rotation of a face normal a collapse may cause (Hoppe's "no flip" check).
  double max_normal_change_deg = 60.0;
  void validate() const;
};

//! One level of detail.
struct HierarchyLevel {
  double fraction = 1.0;  //!< requested vertex fraction
  mesh::TriangleMesh mesh;
  //! For every vertex of the finest input (level 0): its representative vertex at this level.
  std::vector<int> ancestor;
  //! For every vertex of this level: the index of the input vertex it continues.
  std::vector<int> source_vertex;
};

//! Counts of the collapse process.
struct HierarchyStats {
  long long collapses = 0;
  long long rejected_topology = 0;  //!< link condition / manifold checks
  long long rejected_flip = 0;      //!< a face normal would rotate too far
  long long rejected_degenerate = 0;
};

//! The levels, finest first, and how they were made.
struct SurfaceHierarchy {
  std::vector<HierarchyLevel> levels;
  HierarchyStats stats;

  //! Representative at level `to` of vertex `v` of level `from` (to >= from).
  int map_vertex(int from, int v, int to) const { return levels[to].ancestor[levels[from].source_vertex[v]]; }
};

//! Builds the hierarchy by collapsing edges in order of increasing length, each to its
//! midpoint, with Hoppe's consistency checks: the link condition (no change of topology, no
//! non-manifold edge or vertex), no face normal rotating more than max_normal_change_deg,
//! no degenerate triangle. Levels are snapshots of one collapse sequence, so every coarser
//! level is a simplification of every finer one. Requires a closed 2-manifold (throws
//! TopologyError otherwise). Deterministic: the length order is resolved to 0.07 %, ties
//! last-in first-out.
//! `on_level`, when set, is called with each level as soon as it is complete (finest first);
//! the reference stays valid in the returned hierarchy, so another thread may read the level
//! while the coarser ones are built.
SurfaceHierarchy build_hierarchy(
    const mesh::TriangleMesh& input, const HierarchyOptions& options = {},
    const std::function<void(std::size_t, const HierarchyLevel&)>& on_level = {});

}  // namespace brainmatch::hierarchy
