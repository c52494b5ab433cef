#pragma once
//! \file Hierarchical sulcus and gyrus segmentation and sulcus topology graphs (paper,
//! section 7).
#include <vector>

#include "brainmatch/curvature/curvature.h"
#include "brainmatch/hierarchy/hierarchy.h"

namespace brainmatch::segmentation {

//! Options of segment_hierarchy(): the paper's level-of-detail controls and the clean-up.
struct SegmentOptions {
  int smoothing_passes = 0;           //!< area-weighted 1-ring averaging passes of the mean curvature
  int majority_passes = 0;            //!< then 1-ring majority filter passes on concave/convex
  double min_sulcus_area_mm2 = 40.0;  //!< smaller sulci (and gyri) are dropped
  double min_sulcus_depth_mm = 1.5;   //!< coarsest-level sulci shallower than this below the hull are dropped
  int graph_steps = 12;               //!< contour-growing steps (rings) that may separate related sulci
  double graph_gap_mm = 19.0;         //!< and the longest geodesic gap between related sulci
  double extension_mm = 4.0;          //!< how far a fine sulcus may extend beyond its parent's footprint
  double merge_pass_depth_mm =
      0.0;  //!< coarsest level: merge sulci meeting this deep below the hull (0: off)
  double merge_touching_mm =
      2.0;  //!< merge coarsest sulci whose level-0 descendants touch along this long a front (0: off)
  void validate() const;
};

//! A node of the sulcus topology graph: one sulcus at one level.
struct SulcusNode {
  int id = 0;                         //!< 1-based, unique within the level
  Eigen::Vector3d centroid{0, 0, 0};  //!< area-weighted, world RAS mm
  double area_mm2 = 0;
  int vertex_count = 0;
  Eigen::Vector3d mean_normal{0, 0, 0};          //!< area-weighted, unit
  Eigen::Vector3d principal_direction{0, 0, 0};  //!< main axis of the vertex positions
  double extent_mm = 0;                          //!< length along the principal direction
  double depth_mm = 0;  //!< largest distance of a (level-0) sulcus vertex below the convex hull
  int parent = 0;       //!< sulcus id at the next coarser level (0 at the coarsest)
};

//! An edge: the contour grown from one sulcus reached the other.
struct SulcusEdge {
  int a = 0, b = 0;              //!< sulcus ids, a < b
  int steps = 0;                 //!< fewest growing steps (mesh edges) between the two sulci
  double gap_mm = 0;             //!< shortest geodesic gap (along mesh edges) between them
  double contact_length_mm = 0;  //!< length of the front where the two grown regions meet
  double pass_depth_mm = 0;      //!< depth below the convex hull of the deepest point of the front
};

//! Segmentation and graph of one level.
struct LevelSegmentation {
  curvature::Curvature curvature;
  std::vector<int> sulcus;        //!< per vertex: sulcus id, 0 outside sulci
  std::vector<int> gyrus;         //!< per vertex: gyrus id, 0 outside gyri
  std::vector<int> gyrus_parent;  //!< gyrus id -> parent gyrus id (index 0 unused)
  std::vector<SulcusNode> nodes;  //!< sulcus id i is nodes[i - 1]
  std::vector<SulcusEdge> edges;  //!< sorted by (a, b)
};

//! Per level, finest first (index = hierarchy level).
struct HierarchicalSegmentation {
  std::vector<LevelSegmentation> levels;
  long long orphan_vertices = 0;  //!< fine concave vertices with no coarse parent (not sulci)
};

//! Segments every level of the hierarchy, coarsest first.
//!
//! At each level a vertex is concave or convex by the sign of Kdir . n, cleaned by
//! `majority_passes` passes of a 1-ring majority filter. At the coarsest level a sulcus is
//! a connected concave region holding at least one concave-elliptic vertex (a sulcal
//! minimum) and at least `min_sulcus_area_mm2` of surface; gyri likewise from convex
//! regions and convex-elliptic vertices. At a finer level a concave vertex may belong to a
//! sulcus only if its representative at the next coarser level lies in a sulcus, its
//! parent; regions grow only between vertices with the same parent, so every fine sulcus
//! lies inside exactly one coarse sulcus. Fine concave regions with no parent are folds the
//! coarse level did not carry (bumps on gyri): they are not sulci (counted in
//! `orphan_vertices`). Ids are ordered by decreasing area, then lowest vertex index.
//!
//! Graph edges (section 7, Fig. 14): contours grow from all sulci at once, one 1-ring per
//! step, over the vertices outside sulci; two sulci are related when their grown regions
//! meet after at most `graph_steps` steps in total.
//!
//! `curvatures` is empty or holds compute_curvature() of every level, finest first, already
//! computed by the caller (then used instead of computing them again). The steps that are
//! independent per level (curvature, adjacency, the finer levels' graph edges) run on
//! `threads` threads (0: one per core); the result does not depend on it.
HierarchicalSegmentation segment_hierarchy(const hierarchy::SurfaceHierarchy& hierarchy,
                                           const SegmentOptions& options = {},
                                           std::vector<curvature::Curvature> curvatures = {},
                                           int threads = 1);

}  // namespace brainmatch::segmentation
