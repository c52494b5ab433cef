#pragma once
//! \file Nearest-neighbour queries on a fixed 3-D point set (nanoflann k-d tree).
#include <Eigen/Core>
#include <memory>
#include <utility>
#include <vector>

namespace brainmatch::matching {

//! A k-d tree over points that must outlive it. Queries are exact and deterministic (ties:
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

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace brainmatch::matching
