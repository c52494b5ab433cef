// Quality-control slices through the brain centre: the isovalue check, a contour over an
// image, a label map over an image.
#include "brainmatch/render/slices.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "brainmatch/volume/resample.h"

namespace brainmatch::render {

using volume::interpolate_voxel;
using volume::Volume;
using volume::VolumeGeometry;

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

// One of the three slice views: its place in the picture and, per pixel (row-major), the
// continuous voxel index it shows.
struct SliceView {
  int x0 = 0, width = 0, height = 0;
  std::vector<Eigen::Vector3d> ijk;
};

// Axial, coronal and sagittal views through voxel `centre` (see render_isovalue_check for
// the orientation), each voxel `zoom` x `zoom` pixels, side by side with a gap; *width and
// *height receive the picture's size.
std::vector<SliceView> slice_views(const VolumeGeometry& g, const int centre[3], int zoom, int* width,
                                   int* height) {
  int axis_of_world[3] = {-1, -1, -1}, sign_of_world[3] = {1, 1, 1};
  dominant_axes(g, axis_of_world, sign_of_world);
  // Views: (horizontal world axis, vertical world axis, fixed world axis).
  const int views[3][3] = {{0, 1, 2}, {0, 2, 1}, {1, 2, 0}};
  std::vector<SliceView> out(3);
  int x0 = 0;
  *height = 0;
  for (int v = 0; v < 3; ++v) {
    const int ha = axis_of_world[views[v][0]], va = axis_of_world[views[v][1]],
              fa = axis_of_world[views[v][2]];
    const int hs = sign_of_world[views[v][0]], vs = sign_of_world[views[v][1]];
    SliceView& s = out[v];
    s.x0 = x0;
    s.width = g.size[ha] * zoom;
    s.height = g.size[va] * zoom;
    s.ijk.resize(static_cast<std::size_t>(s.width) * s.height);
    const int nu = g.size[ha], nw = g.size[va];
    for (int py = 0; py < s.height; ++py) {
      for (int px = 0; px < s.width; ++px) {
        // Continuous voxel coordinates along the two in-plane axes (pixel centres).
        double u = (px + 0.5) / zoom - 0.5, w = (py + 0.5) / zoom - 0.5;
        if (hs < 0) u = nu - 1 - u;  // world axis increases to the right
        if (vs > 0) w = nw - 1 - w;  // world axis increases upwards
        Eigen::Vector3d ijk;
        ijk[ha] = std::clamp(u, 0.0, nu - 1.0);
        ijk[va] = std::clamp(w, 0.0, nw - 1.0);
        ijk[fa] = std::clamp(centre[fa], 0, g.size[fa] - 1);
        s.ijk[static_cast<std::size_t>(py) * s.width + px] = ijk;
      }
    }
    x0 += s.width + 2 * zoom;
    *height = std::max(*height, s.height);
  }
  *width = out[2].x0 + out[2].width;
  return out;
}

// The grey window: the minimum to the 99.5th percentile of the voxels above it (the
// background of a skull-stripped image would otherwise push the percentile into the white
// matter and saturate it).
std::pair<float, float> grey_window(const Volume& volume) {
  const float lo = *std::min_element(volume.voxels.begin(), volume.voxels.end());
  std::vector<float> sorted;
  for (float v : volume.voxels)
    if (v > lo) sorted.push_back(v);
  if (sorted.empty()) return {lo, lo + 1e-6f};
  const auto p = static_cast<long>(0.995 * static_cast<double>(sorted.size() - 1));
  std::nth_element(sorted.begin(), sorted.begin() + p, sorted.end());
  return {lo, std::max(sorted[p], lo + 1e-6f)};
}

std::uint8_t grey_of(double value, std::pair<float, float> window) {
  const double t = std::clamp((value - window.first) / (window.second - window.first), 0.0, 1.0);
  return static_cast<std::uint8_t>(std::lround(255 * t));
}

// The voxel centre of the voxels `inside` selects, or the grid centre when none does.
template <typename Inside>
void centre_of(const VolumeGeometry& g, Inside inside, int centre[3]) {
  double c[3] = {0, 0, 0};
  double n = 0;
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i)
        if (inside(i, j, k)) {
          c[0] += i;
          c[1] += j;
          c[2] += k;
          n += 1;
        }
  for (int a = 0; a < 3; ++a) centre[a] = n > 0 ? static_cast<int>(std::lround(c[a] / n)) : g.size[a] / 2;
}

}  // namespace

RgbImage render_isovalue_check(const Volume& volume, double iso, int zoom) {
  return render_contour_check(volume, volume, iso, zoom);
}

RgbImage render_contour_check(const Volume& volume, const Volume& field, double iso, int zoom) {
  const auto& g = volume.geometry;
  int centre[3];  // of the voxels above the level, as the slice position
  centre_of(
      g, [&](int i, int j, int k) { return field.at(i, j, k) > iso; }, centre);
  const auto window = grey_window(volume);
  int width = 0, height = 0;
  const auto views = slice_views(g, centre, zoom, &width, &height);
  RgbImage img(width, height);
  for (const auto& view : views) {
    const int W = view.width, H = view.height;
    std::vector<float> sample(view.ijk.size()), grey(view.ijk.size());
    for (std::size_t p = 0; p < sample.size(); ++p) {
      sample[p] = static_cast<float>(interpolate_voxel(field, view.ijk[p]));
      grey[p] = &field == &volume ? sample[p] : static_cast<float>(interpolate_voxel(volume, view.ijk[p]));
    }
    for (int py = 0; py < H; ++py) {
      for (int px = 0; px < W; ++px) {
        const float s = sample[static_cast<std::size_t>(py) * W + px];
        const bool in = s > iso;
        bool edge = false;
        if (px + 1 < W) edge = edge || ((sample[static_cast<std::size_t>(py) * W + px + 1] > iso) != in);
        if (py + 1 < H) edge = edge || ((sample[static_cast<std::size_t>(py + 1) * W + px] > iso) != in);
        if (edge) {
          img.set(view.x0 + px, py, 255, 0, 0);
        } else {
          const auto g8 = grey_of(grey[static_cast<std::size_t>(py) * W + px], window);
          img.set(view.x0 + px, py, g8, g8, g8);
        }
      }
    }
  }
  return img;
}

RgbImage render_label_slices(const Volume& image, const Volume& labels,
                             const std::function<Rgb(int)>& colour_of, int zoom, double opacity) {
  const auto& g = image.geometry;
  int centre[3];  // of the labelled voxels
  centre_of(
      g, [&](int i, int j, int k) { return labels.at(i, j, k) != 0.0f; }, centre);
  const auto window = grey_window(image);
  int width = 0, height = 0;
  const auto views = slice_views(g, centre, zoom, &width, &height);
  RgbImage img(width, height);
  for (const auto& view : views) {
    for (int py = 0; py < view.height; ++py) {
      for (int px = 0; px < view.width; ++px) {
        const Eigen::Vector3d& ijk = view.ijk[static_cast<std::size_t>(py) * view.width + px];
        const double grey = grey_of(interpolate_voxel(image, ijk), window);
        const int l = static_cast<int>(std::lround(labels.at(static_cast<int>(std::lround(ijk[0])),
                                                             static_cast<int>(std::lround(ijk[1])),
                                                             static_cast<int>(std::lround(ijk[2])))));
        std::array<double, 3> rgb{grey, grey, grey};
        if (l != 0) {
          const Rgb c = colour_of(l);
          const std::uint8_t channel[3] = {c.r, c.g, c.b};
          for (int a = 0; a < 3; ++a) rgb[a] = (1 - opacity) * grey + opacity * channel[a];
        }
        img.set(view.x0 + px, py, static_cast<std::uint8_t>(std::lround(rgb[0])),
                static_cast<std::uint8_t>(std::lround(rgb[1])),
                static_cast<std::uint8_t>(std::lround(rgb[2])));
      }
    }
  }
  return img;
}

}  // namespace brainmatch::render
