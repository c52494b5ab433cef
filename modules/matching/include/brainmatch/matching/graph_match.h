#pragma once
//! \file Correspondences between the sulcus nodes of a patient graph and an atlas graph.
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
GraphMatch match_nodes(const std::vector<segmentation::SulcusNode>& patient,
                       const std::vector<segmentation::SulcusNode>& atlas, const Similarity& alignment,
                       const MatchOptions& options = {});

//! Minimum-cost perfect assignment of a square cost matrix (row-major, n x n); returns the
//! column of each row. Deterministic O(n^3) (Kuhn-Munkres with potentials).
std::vector<int> solve_assignment(const std::vector<double>& cost, int n);

}  // namespace brainmatch::matching
