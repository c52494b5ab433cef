// Quality-control slices through the brain centre: the isovalue check, a contour over an
// image, a label map over an image.
#include "brainmatch/render/slices.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cmath>
#include <utility>
#include <vector>

#include "brainmatch/core/error.h"
#include "brainmatch/render/text.h"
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

// Views: (horizontal world axis, vertical world axis, fixed world axis).
constexpr int kViews[3][3] = {{0, 1, 2}, {0, 2, 1}, {1, 2, 0}};
constexpr const char* kViewNames[3] = {"axial", "coronal", "sagittal"};

// View v (0 axial, 1 coronal, 2 sagittal; see render_isovalue_check for the orientation)
// through voxel index `fixed` along the view's through-plane voxel axis, each voxel `zoom` x
// `zoom` pixels, placed at x0.
SliceView one_view(const VolumeGeometry& g, int v, int fixed, int zoom, int x0) {
  int axis_of_world[3] = {-1, -1, -1}, sign_of_world[3] = {1, 1, 1};
  dominant_axes(g, axis_of_world, sign_of_world);
  const int ha = axis_of_world[kViews[v][0]], va = axis_of_world[kViews[v][1]], fa = axis_of_world[kViews[v][2]];
  const int hs = sign_of_world[kViews[v][0]], vs = sign_of_world[kViews[v][1]];
  SliceView s;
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
      ijk[fa] = std::clamp(fixed, 0, g.size[fa] - 1);
      s.ijk[static_cast<std::size_t>(py) * s.width + px] = ijk;
    }
  }
  return s;
}

// The voxel axis view v looks through.
int through_axis(const VolumeGeometry& g, int v) {
  int axis_of_world[3] = {-1, -1, -1}, sign_of_world[3] = {1, 1, 1};
  dominant_axes(g, axis_of_world, sign_of_world);
  return axis_of_world[kViews[v][2]];
}

// Axial, coronal and sagittal views through voxel `centre`, side by side with a gap of 2
// zoom pixels; *width and *height receive the picture's size.
std::vector<SliceView> slice_views(const VolumeGeometry& g, const int centre[3], int zoom, int* width,
                                   int* height) {
  std::vector<SliceView> out;
  int x0 = 0;
  *height = 0;
  for (int v = 0; v < 3; ++v) {
    out.push_back(one_view(g, v, centre[through_axis(g, v)], zoom, x0));
    x0 += out.back().width + 2 * zoom;
    *height = std::max(*height, out.back().height);
  }
  *width = out[2].x0 + out[2].width;
  return out;
}

// Orientation markers on one view at (x0, y0) of width x height: L/R on the axial and
// coronal views (patient right on the right), P/A on the sagittal view.
void mark_view(RgbImage& img, int v, int x0, int y0, int width, int height) {
  const char* left = v == 2 ? "P" : "L";
  const char* right = v == 2 ? "A" : "R";
  const int h = line_height(Font::kSmall) + 2;
  const Rgb ink{255, 255, 90}, box{0, 0, 0};
  draw_tag(img, x0 + 1, y0 + (height - h) / 2, left, ink, box);
  draw_tag(img, x0 + width - text_width(right, Font::kSmall) - 7, y0 + (height - h) / 2, right, ink, box);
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

namespace {

// The label map over the image on one view, its top-left at (view.x0, y0).
void draw_label_view(RgbImage& img, int y0, const SliceView& view, const Volume& image, const Volume& labels,
                     std::pair<float, float> window, const std::function<Rgb(int)>& colour_of, double opacity) {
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
      img.set(view.x0 + px, y0 + py, static_cast<std::uint8_t>(std::lround(rgb[0])),
              static_cast<std::uint8_t>(std::lround(rgb[1])), static_cast<std::uint8_t>(std::lround(rgb[2])));
    }
  }
}

// Copies `from` into `to` with its top-left at (x, y).
void blit(RgbImage& to, const RgbImage& from, int x, int y) {
  for (int r = 0; r < from.height && y + r < to.height; ++r)
    std::copy_n(&from.pixels[static_cast<std::size_t>(r) * from.width * 3], std::min(from.width, to.width - x) * 3,
                &to.pixels[(static_cast<std::size_t>(y + r) * to.width + x) * 3]);
}

}  // namespace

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
  for (const auto& view : views) draw_label_view(img, 0, view, image, labels, window, colour_of, opacity);
  return img;
}

RgbImage with_slice_labels(const RgbImage& slices, const VolumeGeometry& g, int zoom) {
  const int band = line_height(Font::kSmall) + 4;
  RgbImage out(slices.width, slices.height + band);
  blit(out, slices, 0, band);
  int x0 = 0;
  for (int v = 0; v < 3; ++v) {
    // The layout of slice_views(): each view g.size[in-plane axes] * zoom, gaps of 2 zoom.
    int axis_of_world[3] = {-1, -1, -1}, sign_of_world[3] = {1, 1, 1};
    dominant_axes(g, axis_of_world, sign_of_world);
    const int vw = g.size[axis_of_world[kViews[v][0]]] * zoom, vh = g.size[axis_of_world[kViews[v][1]]] * zoom;
    draw_text(out, x0 + (vw - text_width(kViewNames[v], Font::kSmall)) / 2, 2, kViewNames[v], Rgb{235, 235, 235});
    mark_view(out, v, x0, band, vw, vh);
    x0 += vw + 2 * zoom;
  }
  return out;
}

RgbImage render_label_mosaic(const Volume& image, const Volume& labels, const std::function<Rgb(int)>& colour_of,
                             int per_axis, double opacity) {
  if (per_axis < 1) throw InvalidInputError("render_label_mosaic: per_axis must be at least 1");
  const auto& g = image.geometry;
  const int largest = std::max({g.size[0], g.size[1], g.size[2]});
  const int zoom = std::max(1, (180 + largest - 1) / largest);  // views of at least ~180 pixels
  const auto window = grey_window(image);
  // The labelled extent along each voxel axis (the whole grid when nothing is labelled).
  int lo[3] = {g.size[0], g.size[1], g.size[2]}, hi[3] = {-1, -1, -1};
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i)
        if (labels.at(i, j, k) != 0.0f) {
          const int ijk[3] = {i, j, k};
          for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], ijk[a]);
            hi[a] = std::max(hi[a], ijk[a]);
          }
        }
  for (int a = 0; a < 3; ++a)
    if (hi[a] < 0) {
      lo[a] = 0;
      hi[a] = g.size[a] - 1;
    }
  const int gap = 4;
  std::vector<RgbImage> rows;
  for (int v = 0; v < 3; ++v) {
    const int fa = through_axis(g, v);
    std::vector<RgbImage> cells;
    std::vector<std::string> names;
    for (int s = 0; s < per_axis; ++s) {
      const int fixed = lo[fa] + static_cast<int>(std::lround((hi[fa] - lo[fa]) * (s + 1.0) / (per_axis + 1.0)));
      const SliceView view = one_view(g, v, fixed, zoom, 0);
      RgbImage cell(view.width, view.height);
      draw_label_view(cell, 0, view, image, labels, window, colour_of, opacity);
      mark_view(cell, v, 0, 0, view.width, view.height);
      // The slice's world position along its axis, at the grid centre.
      Eigen::Vector3d ijk(0.5 * (g.size[0] - 1), 0.5 * (g.size[1] - 1), 0.5 * (g.size[2] - 1));
      ijk[fa] = fixed;
      const int world_axis = kViews[v][2];
      const double mm = g.to_world(ijk)[world_axis];
      char name[64];
      std::snprintf(name, sizeof name, "%s %c = %.0f mm", kViewNames[v], "xyz"[world_axis], mm);
      names.emplace_back(name);
      cells.push_back(std::move(cell));
    }
    rows.push_back(labelled_row(cells, names, Rgb{0, 0, 0}, gap));
  }
  int width = 0, height = 0;
  for (const auto& r : rows) {
    width = std::max(width, r.width);
    height += r.height + (height > 0 ? gap : 0);
  }
  RgbImage out(width, height);
  int y = 0;
  for (const auto& r : rows) {
    blit(out, r, 0, y);
    y += r.height + gap;
  }
  return out;
}

}  // namespace brainmatch::render
