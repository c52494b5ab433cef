// Intensity samples for the deformation's intensity pairs.
#include "brainmatch/volume/sample.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>

#include "brainmatch/core/error.h"
#include "brainmatch/volume/resample.h"

namespace brainmatch::volume {

GradientSampler::GradientSampler(const Volume& v, int margin) {
  const auto& n = v.geometry.size;
  if (v.voxels.size() != v.geometry.voxel_count() || n[0] < 2 || n[1] < 2 || n[2] < 2)
    throw InvalidInputError("gradient sampler: an image of at least 2 voxels along each axis is needed");
  v_ = crop_to_nonzero(v, margin);
  const Eigen::Matrix3d linear = v_.geometry.voxel_to_ras.topLeftCorner<3, 3>();
  to_index_ = linear.inverse();
  to_index_offset_ = -to_index_ * v_.geometry.voxel_to_ras.topRightCorner<3, 1>();
  index_to_world_gradient_ = to_index_.transpose();
}

bool GradientSampler::sample(const Eigen::Vector3d& world, double* value, Eigen::Vector3d* gradient) const {
  const Eigen::Vector3d c = to_index_ * world + to_index_offset_;
  const auto& n = v_.geometry.size;
  // The differences reach half a voxel each way; trilinear needs the voxel after the floor.
  for (int a = 0; a < 3; ++a)
    if (!(c[a] >= 0.5 && c[a] < n[a] - 1.5)) return false;
  Eigen::Vector3d g;
  for (int a = 0; a < 3; ++a) {
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    step[a] = 0.5;
    g[a] = interpolate_voxel(v_, c + step) - interpolate_voxel(v_, c - step);
  }
  *value = interpolate_voxel(v_, c);
  *gradient = index_to_world_gradient_ * g;
  return true;
}

SteepVoxels steep_voxels(const Volume& v, double share, std::size_t count) {
  if (!(share > 0 && share <= 1)) throw InvalidInputError("steep voxels: the share must lie in (0, 1]");
  const auto& n = v.geometry.size;
  const Eigen::Matrix3d jt = v.geometry.voxel_to_ras.topLeftCorner<3, 3>().inverse().transpose();
  // Gradient lengths of the interior voxels above zero, in memory order.
  std::vector<std::size_t> index;
  std::vector<float> length;
  for (int k = 1; k + 1 < n[2]; ++k)
    for (int j = 1; j + 1 < n[1]; ++j)
      for (int i = 1; i + 1 < n[0]; ++i) {
        if (!(v.at(i, j, k) > 0)) continue;
        const Eigen::Vector3d g(0.5 * (v.at(i + 1, j, k) - v.at(i - 1, j, k)),
                                0.5 * (v.at(i, j + 1, k) - v.at(i, j - 1, k)),
                                0.5 * (v.at(i, j, k + 1) - v.at(i, j, k - 1)));
        index.push_back(v.index(i, j, k));
        length.push_back(static_cast<float>((jt * g).norm()));
      }
  SteepVoxels out;
  if (index.empty() || count == 0) return out;
  std::vector<float> sorted = length;
  const auto rank = std::min(sorted.size() - 1,
                             static_cast<std::size_t>((1.0 - share) * static_cast<double>(sorted.size())));
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(rank), sorted.end());
  const float threshold = sorted[rank];
  out.threshold = threshold;
  std::size_t steep = 0;
  for (float l : length) steep += l >= threshold ? 1 : 0;
  const std::size_t stride = std::max<std::size_t>(1, steep / count);
  std::size_t seen = 0;
  const std::size_t nx = static_cast<std::size_t>(n[0]), nxy = nx * static_cast<std::size_t>(n[1]);
  for (std::size_t s = 0; s < index.size(); ++s) {
    if (length[s] < threshold || seen++ % stride != 0) continue;
    const std::size_t q = index[s];
    const Eigen::Vector3d ijk(static_cast<double>(q % nx),
                              static_cast<double>((q / nx) % static_cast<std::size_t>(n[1])),
                              static_cast<double>(q / nxy));
    out.points.push_back(v.geometry.to_world(ijk));
    out.values.push_back(v.voxels[q]);
  }
  return out;
}

}  // namespace brainmatch::volume
