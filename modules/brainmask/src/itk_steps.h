#pragma once
// The two ITK steps of the front end, on axis-aligned working grids (volume::working_grid),
// with ITK's physical space taken as RAS (both images come from the same conversion):
// affine Mattes-MI registration and the N4 bias field. ITK stays in itk_steps.cpp.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "brainmatch/volume/volume.h"

namespace brainmatch::brainmask::detail {

struct AffineFit {
  Eigen::Matrix4d fixed_to_moving = Eigen::Matrix4d::Identity();  //!< world to world
  double metric = 0;
  int iterations = 0;
};

//! Multi-resolution affine registration (Mattes mutual information, regular-step gradient
//! descent, physical-shift scales) of `moving` onto `fixed`, from `initial`. Deterministic:
//! fixed sampling seed, one work unit.
AffineFit register_affine(const volume::Volume& fixed, const volume::Volume& moving,
                          const Eigen::Matrix4d& initial);

//! N4 on `image` inside `mask` (same working grid); returns the log of the multiplicative
//! bias field on that grid (defined everywhere on it). Deterministic: one work unit.
volume::Volume n4_log_field(const volume::Volume& image, const std::vector<std::uint8_t>& mask);

}  // namespace brainmatch::brainmask::detail
