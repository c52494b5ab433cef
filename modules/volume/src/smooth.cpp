#include "brainmatch/volume/smooth.h"

#include <cmath>

#include "brainmatch/core/error.h"
#include "itk_io.h"

namespace brainmatch::volume {

void SmoothOptions::validate() const {
  if (!(sigma_mm >= 0) || !std::isfinite(sigma_mm)) {
    throw InvalidInputError("--smooth-sigma must be a non-negative number of millimetres");
  }
  if (sigma_mm > kMaxSigmaMm) {
    throw InvalidInputError("--smooth-sigma " + std::to_string(sigma_mm) + " mm is over " +
                            std::to_string(static_cast<int>(kMaxSigmaMm)) +
                            " mm: it would blur the folds (a few mm wide) away; give a smaller sigma");
  }
}

namespace {

// The paper's 3x3x3 discrete Gaussian: the separable kernel exp(-x^2 / 2) at x = -1, 0, 1
// (sigma one voxel), normalised; voxels beyond the border repeat the border value.
Volume gaussian_3x3x3(const Volume& input) {
  const double side = std::exp(-0.5);
  const float w1 = static_cast<float>(side / (1.0 + 2.0 * side));
  const float w0 = 1.0f - 2.0f * w1;
  const auto& sz = input.geometry.size;
  const std::size_t nx = static_cast<std::size_t>(sz[0]), ny = static_cast<std::size_t>(sz[1]);
  const std::size_t nz = static_cast<std::size_t>(sz[2]), plane = nx * ny;
  Volume out = input;
  float* v = out.voxels.data();
  // Along x: rows are contiguous.
  std::vector<float> line(nx);
  for (std::size_t r = 0; r < ny * nz; ++r) {
    float* row = v + r * nx;
    std::copy(row, row + nx, line.begin());
    for (std::size_t i = 0; i < nx; ++i) {
      row[i] = w1 * (line[i > 0 ? i - 1 : 0] + line[i + 1 < nx ? i + 1 : nx - 1]) + w0 * line[i];
    }
  }
  // Along y, a slice at a time, whole rows at once (vectorisable).
  std::vector<float> slice(plane);
  for (std::size_t k = 0; k < nz; ++k) {
    float* s = v + k * plane;
    std::copy(s, s + plane, slice.begin());
    for (std::size_t j = 0; j < ny; ++j) {
      const float* a = slice.data() + (j > 0 ? j - 1 : 0) * nx;
      const float* b = slice.data() + j * nx;
      const float* c = slice.data() + (j + 1 < ny ? j + 1 : ny - 1) * nx;
      float* d = s + j * nx;
      for (std::size_t i = 0; i < nx; ++i) d[i] = w1 * (a[i] + c[i]) + w0 * b[i];
    }
  }
  // Along z, keeping the unsmoothed previous and current slices.
  std::vector<float> previous(v, v + plane), current(plane);
  for (std::size_t k = 0; k < nz; ++k) {
    float* s = v + k * plane;
    std::copy(s, s + plane, current.begin());
    const float* next = k + 1 < nz ? v + (k + 1) * plane : current.data();
    for (std::size_t i = 0; i < plane; ++i) s[i] = w1 * (previous[i] + next[i]) + w0 * current[i];
    std::swap(previous, current);
  }
  return out;
}

}  // namespace

Volume smooth(const Volume& input, const SmoothOptions& options) {
  options.validate();
  if (!options.enabled) return input;
  if (options.sigma_mm == 0.0) return gaussian_3x3x3(input);
  const Eigen::Vector3d sp = input.geometry.spacing();
  Volume out;
  out.geometry = input.geometry;
  out.voxels = detail::itk_discrete_gaussian(input.voxels, input.geometry.size, {sp[0], sp[1], sp[2]},
                                             options.sigma_mm);
  return out;
}

}  // namespace brainmatch::volume
