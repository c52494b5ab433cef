#pragma once
// The deformation's carried-point residual with its analytic Jacobian (internal to the
// matching module; its own header so the Jacobian can be checked against finite differences).
#include <ceres/ceres.h>

#include <Eigen/Core>
#include <algorithm>
#include <vector>

namespace brainmatch::matching::detail {

// A point y (pre-aligned) carried by its nodes, compared with a target: point-to-point (3
// residuals) or, with a normal, point-to-plane (1 residual). Each node is one parameter block
// of 12: A_k column-major (0-8), then t_k (9-11). The residual is linear in them
// (x = sum_k w_k (A_k (y - g_k) + g_k + t_k)), so its Jacobian is written out:
// d x_i / d A_k[i + 3 c] = w_k (y - g_k)_c and d x_i / d t_k[i] = w_k.
// A point-to-plane residual may take one more parameter block, an offset s along the normal
// shared by all pairs: r = (x - q) . n - s, d r / d s = -1.
class CarriedCost : public ceres::CostFunction {
 public:
  CarriedCost(const Eigen::Vector3d& y, const std::vector<Eigen::Vector3d>& g, const std::vector<double>& w,
              const Eigen::Vector3d& q, const Eigen::Vector3d& n, bool plane, bool offset = false)
      : y_(y), g_(g), w_(w), q_(q), n_(n), plane_(plane), offset_(plane && offset) {
    for (std::size_t k = 0; k < g_.size(); ++k) mutable_parameter_block_sizes()->push_back(12);
    if (offset_) mutable_parameter_block_sizes()->push_back(1);
    set_num_residuals(plane ? 1 : 3);
  }
  bool Evaluate(double const* const* p, double* r, double** jacobians) const override {
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < g_.size(); ++k) {
      const Eigen::Map<const Eigen::Matrix3d> a(p[k]);
      const Eigen::Map<const Eigen::Vector3d> t(p[k] + 9);
      x += w_[k] * (a * (y_ - g_[k]) + g_[k] + t);
    }
    if (plane_) {
      r[0] = (x - q_).dot(n_) - (offset_ ? p[g_.size()][0] : 0.0);
    } else {
      for (int i = 0; i < 3; ++i) r[i] = x[i] - q_[i];
    }
    if (jacobians == nullptr) return true;
    if (offset_ && jacobians[g_.size()] != nullptr) jacobians[g_.size()][0] = -1.0;
    for (std::size_t k = 0; k < g_.size(); ++k) {
      double* j = jacobians[k];
      if (j == nullptr) continue;
      const Eigen::Vector3d d = y_ - g_[k];
      if (plane_) {  // one row: d r / d A[i + 3 c] = n_i w d_c, d r / d t_i = n_i w
        for (int c = 0; c < 3; ++c)
          for (int i = 0; i < 3; ++i) j[i + 3 * c] = n_[i] * w_[k] * d[c];
        for (int i = 0; i < 3; ++i) j[9 + i] = n_[i] * w_[k];
      } else {  // rows i (row-major, 12 each): d r_i / d A[i + 3 c] = w d_c, d r_i / d t_i = w
        std::fill(j, j + 36, 0.0);
        for (int i = 0; i < 3; ++i) {
          for (int c = 0; c < 3; ++c) j[12 * i + i + 3 * c] = w_[k] * d[c];
          j[12 * i + 9 + i] = w_[k];
        }
      }
    }
    return true;
  }

 private:
  Eigen::Vector3d y_;
  std::vector<Eigen::Vector3d> g_;
  std::vector<double> w_;
  Eigen::Vector3d q_, n_;
  bool plane_, offset_;
};

}  // namespace brainmatch::matching::detail
