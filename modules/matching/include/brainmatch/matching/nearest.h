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
  explicit NearestPoints(const std::vector<Eigen::Vector3d>& points);
  ~NearestPoints();
  NearestPoints(const NearestPoints&) = delete;
  NearestPoints& operator=(const NearestPoints&) = delete;

  //! Index of the nearest point and its squared distance.
  std::pair<int, double> nearest(const Eigen::Vector3d& q) const;
  //! The k nearest (fewer when the set is smaller), nearest first.
  std::vector<std::pair<int, double>> nearest(const Eigen::Vector3d& q, int k) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace brainmatch::matching
