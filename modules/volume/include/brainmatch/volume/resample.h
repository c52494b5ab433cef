#pragma once
//! \file Sampling a volume at world points, and coarse axis-aligned working grids.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "brainmatch/volume/volume.h"

namespace brainmatch::volume {

//! Trilinear interpolation at a continuous voxel index; indices outside the grid are clamped
//! to its edge (edge voxels replicated).
double interpolate_voxel(const Volume& volume, const Eigen::Vector3d& ijk);

//! Trilinear interpolation at a world point (RAS mm); `outside` beyond half a voxel past the
//! grid's edge.
double sample_world(const Volume& volume, const Eigen::Vector3d& ras, double outside = 0.0);

//! Trilinear interpolation of the indicator "labelled" (voxel != 0) of a label map at a world
//! point (RAS mm); voxels beyond the grid count as unlabelled (not clamped).
double labelled_fraction(const Volume& labels, const Eigen::Vector3d& ras);

//! The part of `volume` within `margin` voxels of the box of its non-zero voxels (the whole grid
//! when all are zero), its origin moved so every kept voxel keeps its world position: a masked
//! brain or a label map, of which most of the grid is zero, for samplers that read the voxels
//! beyond a grid as zero.
Volume crop_to_nonzero(const Volume& volume, int margin);

//! An axis-aligned RAS grid of isotropic `spacing_mm` covering the world bounding box of
//! `geometry` (voxel centres; size at least 2 per axis).
VolumeGeometry working_grid(const VolumeGeometry& geometry, double spacing_mm);

//! `volume` carried onto `grid` (any geometry): each grid voxel gets the mean of the input
//! voxels whose centres fall in it (a box filter, so no aliasing when the grid is coarser),
//! or the trilinear sample at its centre when none does; `outside` beyond the input.
Volume resample_mean(const Volume& volume, const VolumeGeometry& grid, double outside = 0.0);

//! resample_mean() of `volume` times `mask` (0 or 1 per voxel) and of the mask itself, in one
//! pass and without their full-resolution volumes (the same values).
void resample_mean_in_mask(const Volume& volume, const std::vector<std::uint8_t>& mask,
                           const VolumeGeometry& grid, Volume* mean_of_product, Volume* mean_of_mask);

//! `volume` sampled trilinearly at the centres of `grid`'s voxels (`outside` beyond it).
Volume resample_linear(const Volume& volume, const VolumeGeometry& grid, double outside = 0.0);

}  // namespace brainmatch::volume
