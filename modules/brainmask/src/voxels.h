#pragma once
// Small voxel-grid helpers the brain mask's sources share: the grid of a geometry, voxel
// volume, percentiles and histograms of intensities, masks and 0/1 volumes of bit sets.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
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

// A float's bits as an unsigned key in the floats' order (-0 just below +0).
inline std::uint32_t order_key(float f) {
  std::uint32_t u = 0;
  std::memcpy(&u, &f, sizeof u);
  return (u & 0x80000000u) != 0 ? ~u : u | 0x80000000u;
}

// The k-th smallest value of v (0-based): the value std::nth_element puts at k. Large inputs
// (a whole image) are not copied: two counting passes over the keys' high and low halves
// (OASIS-02's 10 M voxels: estimate_background() 0.17 -> 0.07 s, perf samples of one run).
inline float kth_smallest(const std::vector<float>& v, std::size_t k) {
  if (v.size() < (1u << 16)) {
    std::vector<float> c = v;
    std::nth_element(c.begin(), c.begin() + static_cast<long>(k), c.end());
    return c[k];
  }
  std::vector<std::uint32_t> counts(1u << 16, 0);
  for (float f : v) ++counts[order_key(f) >> 16];
  std::uint32_t high = 0;
  while (k >= counts[high]) k -= counts[high++];
  std::fill(counts.begin(), counts.end(), 0);
  for (float f : v) {
    const std::uint32_t key = order_key(f);
    if ((key >> 16) == high) ++counts[key & 0xffffu];
  }
  std::uint32_t low = 0;
  while (k >= counts[low]) k -= counts[low++];
  const std::uint32_t key = high << 16 | low;
  const std::uint32_t u = (key & 0x80000000u) != 0 ? key & 0x7fffffffu : ~key;
  float f = 0;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

inline double percentile(const std::vector<float>& v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<long>(std::floor(q / 100.0 * static_cast<double>(v.size() - 1)));
  return kth_smallest(v, static_cast<std::size_t>(k));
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
