#pragma once
// Ceres parameter blocks of a Similarity (matching-internal): angle-axis (3), log scale (1),
// translation (3), and the templated map they define.
#include <ceres/rotation.h>

#include <Eigen/Geometry>
#include <cmath>

#include "brainmatch/matching/alignment.h"

namespace brainmatch::matching {

struct SimilarityParameters {
  double aa[3] = {0, 0, 0};
  double log_scale = 0;
  double t[3] = {0, 0, 0};

  explicit SimilarityParameters(const Similarity& s) {
    const Eigen::AngleAxisd a(s.rotation);
    for (int k = 0; k < 3; ++k) {
      aa[k] = a.angle() * a.axis()[k];
      t[k] = s.translation[k];
    }
    log_scale = std::log(s.scale);
  }

  Similarity similarity() const {
    Similarity s;
    ceres::AngleAxisToRotationMatrix(aa, ceres::ColumnMajorAdapter3x3(s.rotation.data()));
    s.scale = std::exp(log_scale);
    s.translation = Eigen::Vector3d(t[0], t[1], t[2]);
    return s;
  }
};

// out = exp(log_scale) R(aa) p + t - q.
template <typename T>
void similarity_difference(const T* aa, const T* log_scale, const T* t, const Eigen::Vector3d& p,
                           const Eigen::Vector3d& q, T* out) {
  const T x[3] = {T(p[0]), T(p[1]), T(p[2])};
  T rx[3];
  ceres::AngleAxisRotatePoint(aa, x, rx);
  using std::exp;
  const T s = exp(log_scale[0]);
  for (int k = 0; k < 3; ++k) out[k] = s * rx[k] + t[k] - T(q[k]);
}

}  // namespace brainmatch::matching
