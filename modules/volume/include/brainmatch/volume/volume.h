#pragma once
//! \file A scalar 3-D image with its physical geometry.
#include <Eigen/Dense>
#include <array>
#include <cstddef>
#include <vector>

namespace brainmatch::volume {

//! Where the voxels of a volume sit in the world.
//!
//! The world frame is NIfTI's scanner frame, RAS+ millimetres (x to the right, y anterior,
//! z superior), the frame GIFTI surfaces and NIfTI viewers use. `voxel_to_ras` maps a voxel
//! index (i, j, k, 1), i fastest in memory, to world coordinates; it is a general affine
//! (it may include shear, as a NIfTI sform may).
struct VolumeGeometry {
  std::array<int, 3> size{0, 0, 0};
  Eigen::Matrix4d voxel_to_ras = Eigen::Matrix4d::Identity();

  //! Voxel edge lengths in mm (the column norms of the linear part).
  Eigen::Vector3d spacing() const;
  //! World position (RAS mm) of a continuous voxel index.
  Eigen::Vector3d to_world(const Eigen::Vector3d& ijk) const {
    return voxel_to_ras.topLeftCorner<3, 3>() * ijk + voxel_to_ras.topRightCorner<3, 1>();
  }
  //! Continuous voxel index of a world position.
  Eigen::Vector3d to_voxel(const Eigen::Vector3d& ras) const;
  std::size_t voxel_count() const { return static_cast<std::size_t>(size[0]) * size[1] * size[2]; }
  //! True when the voxel-to-world map reverses orientation (negative determinant).
  bool flips_handedness() const { return voxel_to_ras.topLeftCorner<3, 3>().determinant() < 0; }
};

//! A scalar volume: geometry plus one float per voxel, i fastest, then j, then k.
struct Volume {
  VolumeGeometry geometry;
  std::vector<float> voxels;

  std::size_t index(int i, int j, int k) const {
    return static_cast<std::size_t>(i) +
           static_cast<std::size_t>(geometry.size[0]) *
               (static_cast<std::size_t>(j) + static_cast<std::size_t>(geometry.size[1]) * k);
  }
  float at(int i, int j, int k) const { return voxels[index(i, j, k)]; }
  float& at(int i, int j, int k) { return voxels[index(i, j, k)]; }
};

}  // namespace brainmatch::volume
