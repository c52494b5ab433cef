#pragma once
//! \file Correspondences between the sulcus nodes of a patient graph and an atlas graph.
#include <functional>
#include <vector>

#include "brainmatch/matching/alignment.h"
#include "brainmatch/segmentation/segmentation.h"

namespace brainmatch::matching {

//! Options of match_nodes(). Costs are dimensionless: a pair costs
//! (d / distance_scale_mm)^2 + normal_weight (1 - n_p . n_a) + area_weight |ln(a_p / a_a)|
//! + depth_weight |depth_p - depth_a| / distance_scale_mm, with d the distance between the
//! aligned patient centroid and the atlas centroid; pairs farther than max_distance_mm are
//! not allowed; leaving a node unmatched costs unmatched_cost.
struct MatchOptions {
  double distance_scale_mm = 8.0;
  double max_distance_mm = 25.0;
  double normal_weight = 1.0;
  double area_weight = 0.5;
  double depth_weight = 0.5;
  double unmatched_cost = 4.0;
  //! Rounds of assignment alternating with a robust similarity re-fit (Ceres, Cauchy loss)
  //! of the alignment on the matched centroids. 0: the given alignment is kept.
  int refit_rounds = 3;
  void validate() const;
};

struct NodeMatch {
  int patient = 0;  //!< patient sulcus id
  int atlas = 0;    //!< atlas sulcus id
  double cost = 0;
  double residual_mm = 0;  //!< |T(patient centroid) - atlas centroid| after the re-fit
};

struct GraphMatch {
  std::vector<NodeMatch> matches;  //!< sorted by patient id
  Similarity transform;            //!< patient -> atlas, after the re-fits
  int unmatched_patient = 0, unmatched_atlas = 0;
};

//! Optimal one-to-one assignment (Hungarian algorithm with unmatched slots) of patient
//! nodes to atlas nodes under the cost above, patient centroids mapped by `alignment`.
//! `allowed(patient id, atlas id)`, when given, vetoes pairs (the parents' constraint).
GraphMatch match_nodes(const std::vector<segmentation::SulcusNode>& patient,
                       const std::vector<segmentation::SulcusNode>& atlas, const Similarity& alignment,
                       const MatchOptions& options = {},
                       const std::function<bool(int, int)>& allowed = nullptr);

//! Coarse to fine: the coarsest levels are matched under `alignment` (with re-fits); at each
//! finer level a patient sulcus may pair only with an atlas sulcus whose parent is the match
//! of its own parent (a sulcus whose parent is unmatched may pair with any atlas sulcus
//! whose parent is unmatched too), under the next coarser level's transform, one re-fit.
//! Both segmentations must have the same number of levels. Index = level.
std::vector<GraphMatch> match_hierarchy(const segmentation::HierarchicalSegmentation& patient,
                                        const segmentation::HierarchicalSegmentation& atlas,
                                        const Similarity& alignment, const MatchOptions& options = {});

//! How alike two levels' graphs are under a match.
struct GraphSimilarity {
  int nodes_a = 0, nodes_b = 0, matched = 0;
  int edges_a = 0, edges_b = 0, edges_kept = 0;  //!< edges of A whose matched ends are an edge of B
  double fraction_matched = 0;                   //!< 2 matched / (nodes_a + nodes_b)
  double mean_residual_mm = 0;                   //!< over the matched pairs
  //! Edit-distance-like: (unmatched nodes + edges not kept on either side) / (all nodes + all
  //! edges); 0 for isomorphic matched graphs, 1 when nothing corresponds.
  double edit_distance = 0;
};

//! A is the patient side of `match`, B the atlas side.
GraphSimilarity graph_similarity(const segmentation::LevelSegmentation& a,
                                 const segmentation::LevelSegmentation& b, const GraphMatch& match);

//! Minimum-cost perfect assignment of a square cost matrix (row-major, n x n); returns the
//! column of each row. Deterministic O(n^3) (Kuhn-Munkres with potentials).
std::vector<int> solve_assignment(const std::vector<double>& cost, int n);

}  // namespace brainmatch::matching
