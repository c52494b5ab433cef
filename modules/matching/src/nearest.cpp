#include "brainmatch/matching/nearest.h"

#include <algorithm>
#include <nanoflann.hpp>

#include "brainmatch/core/error.h"

namespace brainmatch::matching {

namespace {
struct Cloud {
  const std::vector<Eigen::Vector3d>* points;
  std::size_t kdtree_get_point_count() const { return points->size(); }
  double kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*points)[i][static_cast<int>(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box& /*box*/) const {
    return false;
  }
};
using Tree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 3, unsigned>;

// nanoflann's k-nearest result set, whose worst distance (the radius beyond which the tree
// skips branches and leaves' points) is at most `bound` from the start. Points at the bound or
// beyond are never added; the others come in the tree's order, as without the bound.
class BoundedKnn {
 public:
  BoundedKnn(std::size_t k, double bound) : set_(k), bound_(bound) {}
  void init(unsigned* index, double* d2) { set_.init(index, d2); }
  std::size_t size() const { return set_.size(); }
  bool full() const { return set_.full(); }
  bool addPoint(double d2, unsigned index) { return set_.addPoint(d2, index); }
  double worstDist() const { return std::min(bound_, set_.worstDist()); }

 private:
  nanoflann::KNNResultSet<double, unsigned, std::size_t> set_;
  double bound_;
};
}  // namespace

// The tree is built over the points as given, then its leaves' points are copied in the tree's
// order and the tree pointed at the copy: a leaf's points are then contiguous in memory
// instead of scattered over the input. The split values, the bounding boxes and the order in
// which points are visited and compared do not change, so every query finds the same
// neighbours at the same distances in the same order; only the indices found are mapped back
// through `original`.
struct NearestPoints::Impl {
  Impl(const std::vector<Eigen::Vector3d>& p, int leaf_size)
      : cloud{&p}, tree(3, cloud, {static_cast<std::size_t>(leaf_size)}) {
    tree.buildIndex();
    original = tree.vAcc;
    in_tree_order.resize(original.size());
    for (std::size_t i = 0; i < original.size(); ++i) {
      in_tree_order[i] = p[original[i]];
      tree.vAcc[i] = static_cast<unsigned>(i);
    }
    cloud.points = &in_tree_order;
  }
  void map_back(unsigned* index, std::size_t n) const {
    for (std::size_t i = 0; i < n; ++i) index[i] = original[index[i]];
  }
  std::vector<unsigned> original;  // input index of the tree's i-th point
  std::vector<Eigen::Vector3d> in_tree_order;
  Cloud cloud;
  Tree tree;
};

NearestPoints::NearestPoints(const std::vector<Eigen::Vector3d>& points, int leaf_size) {
  if (points.empty()) throw InvalidInputError("nearest-neighbour search: empty point set");
  if (leaf_size < 1) throw InvalidInputError("nearest-neighbour search: leaf size must be at least 1");
  impl_ = std::make_unique<Impl>(points, leaf_size);
}

NearestPoints::~NearestPoints() = default;

std::pair<int, double> NearestPoints::nearest(const Eigen::Vector3d& q) const {
  unsigned index = 0;
  double d2 = 0;
  impl_->tree.knnSearch(q.data(), 1, &index, &d2);
  impl_->map_back(&index, 1);
  return {static_cast<int>(index), d2};
}

std::vector<std::pair<int, double>> NearestPoints::nearest(const Eigen::Vector3d& q, int k) const {
  std::vector<unsigned> index(static_cast<std::size_t>(k));
  std::vector<double> d2(static_cast<std::size_t>(k));
  const std::size_t found =
      impl_->tree.knnSearch(q.data(), static_cast<std::size_t>(k), index.data(), d2.data());
  impl_->map_back(index.data(), found);
  std::vector<std::pair<int, double>> out;
  out.reserve(found);
  for (std::size_t i = 0; i < found; ++i) out.emplace_back(static_cast<int>(index[i]), d2[i]);
  return out;
}

int NearestPoints::nearest(const Eigen::Vector3d& q, int k, unsigned* index, double* d2) const {
  const std::size_t found = impl_->tree.knnSearch(q.data(), static_cast<std::size_t>(k), index, d2);
  impl_->map_back(index, found);
  return static_cast<int>(found);
}

int NearestPoints::nearest(const Eigen::Vector3d& q, int k, unsigned* index, double* d2,
                           double bound_d2) const {
  BoundedKnn set(static_cast<std::size_t>(k), bound_d2);
  set.init(index, d2);
  impl_->tree.findNeighbors(set, q.data(), nanoflann::SearchParams());
  impl_->map_back(index, set.size());
  return static_cast<int>(set.size());
}

bool NearestPoints::holds(const std::vector<Eigen::Vector3d>& points) const {
  const Impl& m = *impl_;
  if (points.size() != m.original.size()) return false;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (points[m.original[i]] != m.in_tree_order[i]) return false;
  return true;
}

int NearestPoints::nearest_from(const Eigen::Vector3d& q, const Eigen::Vector3d& p, double p_kth_d2, int k,
                                unsigned* index, double* d2, double cap_d2) const {
  if (p_kth_d2 >= 0) {
    const double bound = std::min(cap_d2, knn_bound(q, p, p_kth_d2));
    const int found = nearest(q, k, index, d2, bound);
    if (found == k || bound >= cap_d2) return found;
  }
  return nearest(q, k, index, d2, cap_d2);
}

}  // namespace brainmatch::matching
