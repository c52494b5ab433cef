#pragma once
//! \file Presmoothing of the volume before isosurface extraction (paper, section 4).
#include "brainmatch/volume/volume.h"

namespace brainmatch::volume {

//! The largest Gaussian sigma smooth() takes, mm (folds are a few mm wide).
constexpr double kMaxSigmaMm = 20.0;

//! Options for smooth().
struct SmoothOptions {
  bool enabled = true;
  //! Gaussian standard deviation in mm. 0 selects the paper's 3x3x3 discrete Gaussian
  //! (the sampled kernel exp(-x²/2) at x = -1, 0, 1, normalised: sigma one voxel).
  double sigma_mm = 0.0;
  void validate() const;
};

//! Smooths the volume; geometry is unchanged. The default 3x3x3 kernel is applied directly
//! (separable, three passes); a sigma in mm uses ITK's DiscreteGaussianImageFilter with the
//! image spacing. Both are deterministic for any thread count. Returns a copy when disabled.
Volume smooth(const Volume& input, const SmoothOptions& options = {});

}  // namespace brainmatch::volume
