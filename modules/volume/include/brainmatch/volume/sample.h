#pragma once
//! \file Intensities and their gradients at world points, and the steep voxels of an image:
//! the image side of the deformation's intensity pairs.
#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "brainmatch/volume/volume.h"

namespace brainmatch::volume {

//! Trilinear samples of a volume at world points (interpolate_voxel()), with the world
//! gradient of the interpolant by central differences at +-half a voxel along each voxel axis.
class GradientSampler {
 public:
  //! Keeps a copy of `v` cropped to the box of its non-zero voxels plus `margin` voxels (a
  //! masked brain: most of the grid is zero).
  explicit GradientSampler(const Volume& v, int margin = 3);
  //! False (nothing written) where the point or its differences leave the grid.
  bool sample(const Eigen::Vector3d& world, double* value, Eigen::Vector3d* gradient) const;
  const Volume& volume() const { return v_; }

 private:
  Volume v_;
  Eigen::Matrix3d to_index_ = Eigen::Matrix3d::Identity();  // world -> continuous index
  Eigen::Vector3d to_index_offset_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d index_to_world_gradient_ = Eigen::Matrix3d::Identity();  // J^-T
};

//! Points of an image to pair by intensity: among the voxels above zero, those whose
//! gradient (central differences, world units) is among the steepest `share`, every k-th of
//! them in memory order so that about `count` remain.
struct SteepVoxels {
  std::vector<Eigen::Vector3d> points;  //!< world mm
  std::vector<double> values;
  double threshold = 0;  //!< the gradient length (intensity per mm) they reach
};
SteepVoxels steep_voxels(const Volume& v, double share, std::size_t count);

}  // namespace brainmatch::volume
