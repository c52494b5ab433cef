#pragma once
// Small voxel-grid helpers the brain mask's sources share: the grid of a geometry, voxel
// volume, percentiles and histograms of intensities, masks and 0/1 volumes of bit sets.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "brainmatch/brainmask/brainmask.h"
#include "morphology.h"

namespace brainmatch::brainmask::detail {

inline Grid grid_of(const volume::VolumeGeometry& g) {
  Grid grid;
  grid.size = g.size;
  grid.spacing = g.spacing();
  return grid;
}

inline double voxel_ml(const volume::VolumeGeometry& g) {
  return std::abs(g.voxel_to_ras.topLeftCorner<3, 3>().determinant()) / 1000.0;
}

inline double percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<long>(std::floor(q / 100.0 * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

// Histogram of `values` over [lo, hi] in `bins` bins (ends clamped) and their centres.
inline void histogram(const std::vector<float>& values, double lo, double hi, int bins,
                      std::vector<double>* counts, std::vector<double>* centres) {
  counts->assign(bins, 0.0);
  centres->resize(bins);
  const double w = (hi - lo) / bins;
  for (int b = 0; b < bins; ++b) (*centres)[b] = lo + (b + 0.5) * w;
  for (float v : values) {
    const int b = std::clamp(static_cast<int>(std::floor((v - lo) / w)), 0, bins - 1);
    (*counts)[b] += 1;
  }
}

inline Mask make_mask(const volume::VolumeGeometry& g, Bits bits) {
  Mask m;
  m.geometry = g;
  m.inside = std::move(bits);
  return m;
}

inline volume::Volume bits_volume(const volume::VolumeGeometry& g, const Bits& bits) {
  volume::Volume v;
  v.geometry = g;
  v.voxels.assign(bits.begin(), bits.end());
  return v;
}

}  // namespace brainmatch::brainmask::detail
