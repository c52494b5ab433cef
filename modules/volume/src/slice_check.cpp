#include "brainmatch/volume/slice_check.h"

#include <algorithm>
#include <cmath>

namespace brainmatch::volume {

namespace {

// For world axis w (0 = R, 1 = A, 2 = S), the voxel axis that moves most along it and the
// sign of that motion.
void dominant_axes(const VolumeGeometry& g, int axis_of_world[3], int sign_of_world[3]) {
  const Eigen::Matrix3d m = g.voxel_to_ras.topLeftCorner<3, 3>();
  bool taken[3] = {false, false, false};
  // Assign greedily: the (world, voxel) pair with the largest normalised component first.
  for (int round = 0; round < 3; ++round) {
    double best = -1;
    int bw = 0, bv = 0;
    for (int w = 0; w < 3; ++w) {
      if (axis_of_world[w] >= 0) continue;
      for (int v = 0; v < 3; ++v) {
        if (taken[v]) continue;
        const double c = std::abs(m(w, v)) / m.col(v).norm();
        if (c > best) {
          best = c;
          bw = w;
          bv = v;
        }
      }
    }
    axis_of_world[bw] = bv;
    sign_of_world[bw] = m(bw, bv) >= 0 ? 1 : -1;
    taken[bv] = true;
  }
}

}  // namespace

RgbImage render_isovalue_check(const Volume& volume, double iso, int zoom) {
  const auto& g = volume.geometry;
  int axis_of_world[3] = {-1, -1, -1}, sign_of_world[3] = {1, 1, 1};
  dominant_axes(g, axis_of_world, sign_of_world);
  // Centre of the voxels above the isovalue, as the slice position.
  double c[3] = {0, 0, 0};
  double n = 0;
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i)
        if (volume.at(i, j, k) > iso) {
          c[0] += i;
          c[1] += j;
          c[2] += k;
          n += 1;
        }
  int centre[3];
  for (int a = 0; a < 3; ++a) centre[a] = n > 0 ? static_cast<int>(std::lround(c[a] / n)) : g.size[a] / 2;
  float lo = *std::min_element(volume.voxels.begin(), volume.voxels.end());
  float hi = *std::max_element(volume.voxels.begin(), volume.voxels.end());
  {
    std::vector<float> sorted(volume.voxels);
    const auto p = static_cast<long>(0.995 * static_cast<double>(sorted.size() - 1));
    std::nth_element(sorted.begin(), sorted.begin() + p, sorted.end());
    hi = std::max(sorted[p], lo + 1e-6f);
  }
  // Views: (horizontal world axis, vertical world axis, fixed world axis).
  const int views[3][3] = {{0, 1, 2}, {0, 2, 1}, {1, 2, 0}};
  int widths[3], heights[3];
  for (int v = 0; v < 3; ++v) {
    widths[v] = g.size[axis_of_world[views[v][0]]] * zoom;
    heights[v] = g.size[axis_of_world[views[v][1]]] * zoom;
  }
  const int width = widths[0] + widths[1] + widths[2] + 4 * zoom;
  const int height = std::max({heights[0], heights[1], heights[2]});
  RgbImage img(width, height);
  int x0 = 0;
  for (int v = 0; v < 3; ++v) {
    const int ha = axis_of_world[views[v][0]], va = axis_of_world[views[v][1]],
              fa = axis_of_world[views[v][2]];
    const int hs = sign_of_world[views[v][0]], vs = sign_of_world[views[v][1]];
    const int W = widths[v], H = heights[v];
    std::vector<float> sample(static_cast<std::size_t>(W) * H);
    for (int py = 0; py < H; ++py) {
      for (int px = 0; px < W; ++px) {
        // Continuous voxel coordinates along the two in-plane axes (pixel centres).
        double u = (px + 0.5) / zoom - 0.5, w = (py + 0.5) / zoom - 0.5;
        const int nu = g.size[ha], nw = g.size[va];
        if (hs < 0) u = nu - 1 - u;  // world axis increases to the right
        if (vs > 0) w = nw - 1 - w;  // world axis increases upwards
        u = std::clamp(u, 0.0, nu - 1.0);
        w = std::clamp(w, 0.0, nw - 1.0);
        const int u0 = std::min(static_cast<int>(u), nu - 2 < 0 ? 0 : nu - 2);
        const int w0 = std::min(static_cast<int>(w), nw - 2 < 0 ? 0 : nw - 2);
        const double fu = u - u0, fw = w - w0;
        auto at = [&](int uu, int ww) {
          int ijk[3];
          ijk[ha] = std::min(uu, nu - 1);
          ijk[va] = std::min(ww, nw - 1);
          ijk[fa] = std::clamp(centre[fa], 0, g.size[fa] - 1);
          return static_cast<double>(volume.at(ijk[0], ijk[1], ijk[2]));
        };
        const double val = (1 - fu) * (1 - fw) * at(u0, w0) + fu * (1 - fw) * at(u0 + 1, w0) +
                           (1 - fu) * fw * at(u0, w0 + 1) + fu * fw * at(u0 + 1, w0 + 1);
        sample[static_cast<std::size_t>(py) * W + px] = static_cast<float>(val);
      }
    }
    for (int py = 0; py < H; ++py) {
      for (int px = 0; px < W; ++px) {
        const float s = sample[static_cast<std::size_t>(py) * W + px];
        const bool in = s > iso;
        bool edge = false;
        if (px + 1 < W) edge = edge || ((sample[static_cast<std::size_t>(py) * W + px + 1] > iso) != in);
        if (py + 1 < H) edge = edge || ((sample[static_cast<std::size_t>(py + 1) * W + px] > iso) != in);
        if (edge) {
          img.set(x0 + px, py, 255, 0, 0);
        } else {
          const double t = std::clamp((s - lo) / (hi - lo), 0.0f, 1.0f);
          const auto grey = static_cast<std::uint8_t>(std::lround(255 * t));
          img.set(x0 + px, py, grey, grey, grey);
        }
      }
    }
    x0 += W + 2 * zoom;
  }
  return img;
}

}  // namespace brainmatch::volume
