#pragma once
//! \file Nearest-neighbour queries on a fixed 3-D point set (nanoflann k-d tree).
#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

namespace brainmatch::matching {

//! A k-d tree over a copy of the points (in the tree's order). Queries are exact and deterministic (ties:
//! the tree's order, fixed by the input order).
class NearestPoints {
 public:
  //! `leaf_size`: points per leaf of the tree. Measured (build/bench/bench_vote, 64-NN on
  //! 297 k points): leaves of 10-64 change the query time by at most 4 %, and neighbours at
  //! equal distances may come in another order, so keep the default.
  explicit NearestPoints(const std::vector<Eigen::Vector3d>& points, int leaf_size = 10);
  ~NearestPoints();
  NearestPoints(const NearestPoints&) = delete;
  NearestPoints& operator=(const NearestPoints&) = delete;

  //! Index of the nearest point and its squared distance.
  std::pair<int, double> nearest(const Eigen::Vector3d& q) const;
  //! The k nearest (fewer when the set is smaller), nearest first.
  std::vector<std::pair<int, double>> nearest(const Eigen::Vector3d& q, int k) const;
  //! The same without allocating: fills `index` and `d2` (room for k each), returns how many.
  int nearest(const Eigen::Vector3d& q, int k, unsigned* index, double* d2) const;
  //! The same among the points closer than sqrt(`bound_d2`) only: the tree skips every branch
  //! beyond it, so a tight bound makes the query faster; returns how many (fewer than k when
  //! fewer points lie within). When the bound is above the k-th squared distance (see
  //! knn_bound()), the answer is that of the unbounded query.
  int nearest(const Eigen::Vector3d& q, int k, unsigned* index, double* d2, double bound_d2) const;
  //! The same k nearest of `q` (those within sqrt(`cap_d2`)), found faster from the answer of
  //! a nearby query at `p`: `p_kth_d2` is the k-th squared distance found there (< 0: none
  //! known, an unbounded search). The search is bounded by knn_bound(); should rounding ever
  //! leave it short, it is asked again without that bound. Returns how many.
  int nearest_from(const Eigen::Vector3d& q, const Eigen::Vector3d& p, double p_kth_d2, int k,
                   unsigned* index, double* d2, double cap_d2 = std::numeric_limits<double>::max()) const;
  //! Whether the tree was built on exactly `points` (the same values in the same order), so
  //! that one tree can serve every copy of a point set (a linear check).
  bool holds(const std::vector<Eigen::Vector3d>& points) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

//! A bound for the k nearest of `q` from an answer at a nearby point `p`: the k points found
//! within sqrt(`p_kth_d2`) of p all lie within sqrt(p_kth_d2) + |q - p| of q (the triangle
//! inequality), so the k-th squared distance of q is at most the square of that. Widened by a
//! relative 1e-9 for rounding. Queries in a mesh's vertex order or a volume's scan order are
//! near each other: measured on 297 k vertices (64-NN), the bounded queries took 18 % less time
//! with the same neighbours in the same order.
inline double knn_bound(const Eigen::Vector3d& q, const Eigen::Vector3d& p, double p_kth_d2) {
  const double r = std::sqrt(p_kth_d2) + (q - p).norm();
  return r * r * (1 + 1e-9) + 1e-300;
}

}  // namespace brainmatch::matching
