// Trilinear sampling and box-filtered working grids (the one sampler of the project).
#include "brainmatch/volume/resample.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "brainmatch/core/error.h"

namespace brainmatch::volume {

double interpolate_voxel(const Volume& v, const Eigen::Vector3d& ijk) {
  const auto& s = v.geometry.size;
  int i0[3];
  double f[3];
  for (int a = 0; a < 3; ++a) {
    const double c = std::clamp(ijk[a], 0.0, s[a] - 1.0);
    i0[a] = std::min(static_cast<int>(c), std::max(0, s[a] - 2));
    f[a] = s[a] > 1 ? c - i0[a] : 0.0;
  }
  double val = 0;
  for (int c = 0; c < 8; ++c) {
    const int i = std::min(i0[0] + (c & 1), s[0] - 1), j = std::min(i0[1] + ((c >> 1) & 1), s[1] - 1),
              k = std::min(i0[2] + ((c >> 2) & 1), s[2] - 1);
    const double w =
        ((c & 1) ? f[0] : 1 - f[0]) * (((c >> 1) & 1) ? f[1] : 1 - f[1]) * (((c >> 2) & 1) ? f[2] : 1 - f[2]);
    if (w != 0) val += w * v.at(i, j, k);
  }
  return val;
}

double sample_world(const Volume& v, const Eigen::Vector3d& ras, double outside) {
  const Eigen::Vector3d ijk = v.geometry.to_voxel(ras);
  for (int a = 0; a < 3; ++a)
    if (ijk[a] < -0.5 || ijk[a] > v.geometry.size[a] - 0.5) return outside;
  return interpolate_voxel(v, ijk);
}

double labelled_fraction(const Volume& v, const Eigen::Vector3d& world) {
  const Eigen::Vector3d ijk = v.geometry.to_voxel(world);
  const int i0 = static_cast<int>(std::floor(ijk[0])), j0 = static_cast<int>(std::floor(ijk[1])),
            k0 = static_cast<int>(std::floor(ijk[2]));
  const double fx = ijk[0] - i0, fy = ijk[1] - j0, fz = ijk[2] - k0;
  const auto& s = v.geometry.size;
  double sum = 0;
  for (int c = 0; c < 8; ++c) {
    const int i = i0 + (c & 1), j = j0 + ((c >> 1) & 1), k = k0 + ((c >> 2) & 1);
    if (i < 0 || j < 0 || k < 0 || i >= s[0] || j >= s[1] || k >= s[2]) continue;
    if (v.voxels[v.index(i, j, k)] == 0.0f) continue;
    sum += ((c & 1) ? fx : 1 - fx) * (((c >> 1) & 1) ? fy : 1 - fy) * (((c >> 2) & 1) ? fz : 1 - fz);
  }
  return sum;
}

Volume crop_to_nonzero(const Volume& v, int margin) {
  const auto& n = v.geometry.size;
  std::array<int, 3> lo{n[0], n[1], n[2]}, hi{-1, -1, -1};
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        if (v.at(i, j, k) == 0.0f) continue;
        const std::array<int, 3> p{i, j, k};
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::min(lo[a], p[a]);
          hi[a] = std::max(hi[a], p[a]);
        }
      }
  if (hi[0] < 0) lo = {0, 0, 0}, hi = {n[0] - 1, n[1] - 1, n[2] - 1};  // all zero: keep the grid
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(0, lo[a] - margin);
    hi[a] = std::min(n[a] - 1, hi[a] + margin);
  }
  Volume out;
  out.geometry.size = {hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1};
  out.geometry.voxel_to_ras = v.geometry.voxel_to_ras;
  out.geometry.voxel_to_ras.topRightCorner<3, 1>() =
      v.geometry.to_world(Eigen::Vector3d(lo[0], lo[1], lo[2]));
  out.voxels.resize(out.geometry.voxel_count());
  for (int k = 0; k < out.geometry.size[2]; ++k)
    for (int j = 0; j < out.geometry.size[1]; ++j)
      for (int i = 0; i < out.geometry.size[0]; ++i) out.at(i, j, k) = v.at(i + lo[0], j + lo[1], k + lo[2]);
  return out;
}

VolumeGeometry working_grid(const VolumeGeometry& g, double spacing_mm) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d ijk((c & 1) ? g.size[0] - 1 : 0, (c & 2) ? g.size[1] - 1 : 0,
                              (c & 4) ? g.size[2] - 1 : 0);
    const Eigen::Vector3d p = g.to_world(ijk);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  VolumeGeometry w;
  for (int a = 0; a < 3; ++a)
    w.size[a] = std::max(2, static_cast<int>(std::ceil((hi[a] - lo[a]) / spacing_mm)) + 1);
  w.voxel_to_ras = Eigen::Matrix4d::Identity();
  w.voxel_to_ras.topLeftCorner<3, 3>() *= spacing_mm;
  // Centre the grid on the box.
  for (int a = 0; a < 3; ++a)
    w.voxel_to_ras(a, 3) = 0.5 * (lo[a] + hi[a]) - 0.5 * spacing_mm * (w.size[a] - 1);
  return w;
}

Volume resample_linear(const Volume& v, const VolumeGeometry& grid, double outside) {
  Volume out;
  out.geometry = grid;
  out.voxels.resize(grid.voxel_count());
  const Eigen::Matrix4d to_src = v.geometry.voxel_to_ras.inverse() * grid.voxel_to_ras;
  const Eigen::Matrix3d m = to_src.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = to_src.topRightCorner<3, 1>();
  std::size_t q = 0;
  for (int k = 0; k < grid.size[2]; ++k)
    for (int j = 0; j < grid.size[1]; ++j)
      for (int i = 0; i < grid.size[0]; ++i, ++q) {
        const Eigen::Vector3d ijk = m * Eigen::Vector3d(i, j, k) + t;
        bool in = true;
        for (int a = 0; a < 3; ++a) in = in && ijk[a] >= -0.5 && ijk[a] <= v.geometry.size[a] - 0.5;
        out.voxels[q] = static_cast<float>(in ? interpolate_voxel(v, ijk) : outside);
      }
  return out;
}

namespace {

// Calls visit(q, g) for each input voxel q whose centre falls in grid voxel g (the nearest grid
// centre), in voxel order.
template <typename Visit>
void for_each_voxel_cell(const VolumeGeometry& from, const VolumeGeometry& grid, Visit visit) {
  const Eigen::Matrix4d to_grid = grid.voxel_to_ras.inverse() * from.voxel_to_ras;
  const Eigen::Matrix3d m = to_grid.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = to_grid.topRightCorner<3, 1>();
  const auto& gs = grid.size;
  // std::lround, inline (a library call, 3 per voxel): x - trunc(x) is exact.
  const auto round_half_away = [](double x) {
    if (!(std::abs(x) < 1e15)) return x < 0 ? -(1L << 50) : (1L << 50);  // outside any grid
    const auto whole = static_cast<long>(x);
    const double rest = x - static_cast<double>(whole);
    return rest >= 0.5 ? whole + 1 : rest <= -0.5 ? whole - 1 : whole;
  };
  std::size_t q = 0;
  for (int k = 0; k < from.size[2]; ++k)
    for (int j = 0; j < from.size[1]; ++j) {
      const Eigen::Vector3d row = m * Eigen::Vector3d(0, j, k) + t;
      const Eigen::Vector3d step = m.col(0);
      for (int i = 0; i < from.size[0]; ++i, ++q) {
        const Eigen::Vector3d p = row + step * i;
        const long gi = round_half_away(p[0]), gj = round_half_away(p[1]), gk = round_half_away(p[2]);
        if (gi < 0 || gj < 0 || gk < 0 || gi >= gs[0] || gj >= gs[1] || gk >= gs[2]) continue;
        visit(q, static_cast<std::size_t>(gi) +
                     static_cast<std::size_t>(gs[0]) *
                         (static_cast<std::size_t>(gj) + static_cast<std::size_t>(gs[1]) * gk));
      }
    }
}

}  // namespace

Volume resample_mean(const Volume& v, const VolumeGeometry& grid, double outside) {
  Volume out = resample_linear(v, grid, outside);
  std::vector<double> sum(grid.voxel_count(), 0.0);
  std::vector<int> count(grid.voxel_count(), 0);
  for_each_voxel_cell(v.geometry, grid, [&](std::size_t q, std::size_t g) {
    sum[g] += v.voxels[q];
    ++count[g];
  });
  for (std::size_t g = 0; g < sum.size(); ++g)
    if (count[g] > 0) out.voxels[g] = static_cast<float>(sum[g] / count[g]);
  return out;
}

void resample_mean_in_mask(const Volume& v, const std::vector<std::uint8_t>& mask, const VolumeGeometry& grid,
                           Volume* mean_of_product, Volume* mean_of_mask) {
  if (mask.size() != v.voxels.size())
    throw InvalidInputError("resampling inside a mask: one flag per voxel of the image needed");
  std::vector<double> product(grid.voxel_count(), 0.0), share(grid.voxel_count(), 0.0);
  std::vector<int> count(grid.voxel_count(), 0);
  for_each_voxel_cell(v.geometry, grid, [&](std::size_t q, std::size_t g) {
    const float in = mask[q];  // as the 0/1 volume holds it
    product[g] += in * v.voxels[q];
    share[g] += in;
    ++count[g];
  });
  mean_of_product->geometry = mean_of_mask->geometry = grid;
  mean_of_product->voxels.assign(grid.voxel_count(), 0.0f);
  mean_of_mask->voxels.assign(grid.voxel_count(), 0.0f);
  // A grid voxel no input centre falls in lies beyond the input when the grid is not finer
  // (its centre within the input would have the nearest input voxel fall in it): there
  // resample_mean() samples 0. Finer grids take the long way.
  const Eigen::Matrix4d to_src = v.geometry.voxel_to_ras.inverse() * grid.voxel_to_ras;
  bool beyond = true;
  std::size_t g = 0;
  for (int k = 0; k < grid.size[2]; ++k)
    for (int j = 0; j < grid.size[1]; ++j)
      for (int i = 0; i < grid.size[0]; ++i, ++g) {
        if (count[g] > 0) {
          mean_of_product->voxels[g] = static_cast<float>(product[g] / count[g]);
          mean_of_mask->voxels[g] = static_cast<float>(share[g] / count[g]);
          continue;
        }
        const Eigen::Vector3d ijk =
            to_src.topLeftCorner<3, 3>() * Eigen::Vector3d(i, j, k) + to_src.topRightCorner<3, 1>();
        bool in = true;
        for (int a = 0; a < 3; ++a) in = in && ijk[a] >= -0.5 && ijk[a] <= v.geometry.size[a] - 0.5;
        beyond = beyond && !in;
      }
  if (beyond) return;
  Volume inside = v, flags = v;
  for (std::size_t q = 0; q < mask.size(); ++q) {
    flags.voxels[q] = mask[q];
    inside.voxels[q] *= flags.voxels[q];
  }
  *mean_of_product = resample_mean(inside, grid);
  *mean_of_mask = resample_mean(flags, grid);
}

}  // namespace brainmatch::volume
