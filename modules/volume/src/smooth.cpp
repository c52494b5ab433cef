#include "brainmatch/volume/smooth.h"

#include <cmath>

#include "brainmatch/core/error.h"
#include "itk_io.h"

namespace brainmatch::volume {

void SmoothOptions::validate() const {
  if (!(sigma_mm >= 0) || !std::isfinite(sigma_mm)) {
    throw InvalidInputError("--smooth-sigma must be a non-negative number of millimetres");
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
  const std::size_t stride[3] = {1, static_cast<std::size_t>(sz[0]),
                                 static_cast<std::size_t>(sz[0]) * static_cast<std::size_t>(sz[1])};
  Volume out = input;
  std::vector<float> line;
  for (int axis = 0; axis < 3; ++axis) {
    const int n = sz[axis];
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    line.resize(static_cast<std::size_t>(n));
    for (int q = 0; q < sz[a2]; ++q) {
      for (int p = 0; p < sz[a1]; ++p) {
        float* base = out.voxels.data() + stride[a1] * p + stride[a2] * q;
        const std::size_t s = stride[axis];
        for (int i = 0; i < n; ++i) line[i] = base[s * i];
        for (int i = 0; i < n; ++i) {
          const float l = line[i > 0 ? i - 1 : 0];
          const float r = line[i + 1 < n ? i + 1 : n - 1];
          base[s * i] = w1 * (l + r) + w0 * line[i];
        }
      }
    }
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
