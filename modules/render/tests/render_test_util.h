#pragma once
// Meshes with known pictures (the shared icosphere, a torus) and pixel probes shared by the
// render tests.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "brainmatch/render/render.h"
#include "brainmatch/testing/shapes.h"

namespace brainmatch::render::test {

using shapes::icosphere;

inline const double kPi = std::acos(-1.0);

// Torus around the z axis, CCW seen from outside.
inline mesh::TriangleMesh torus(double big_r, double small_r, int nu, int nv, const Eigen::Vector3d& centre) {
  mesh::TriangleMesh m;
  for (int i = 0; i < nu; ++i) {
    const double u = 2 * kPi * i / nu;
    for (int j = 0; j < nv; ++j) {
      const double v = 2 * kPi * j / nv;
      const double rr = big_r + small_r * std::cos(v);
      m.vertices.push_back(centre +
                           Eigen::Vector3d(rr * std::cos(u), rr * std::sin(u), small_r * std::sin(v)));
    }
  }
  const auto id = [&](int i, int j) { return ((i + nu) % nu) * nv + (j + nv) % nv; };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return m;
}

inline Rgb pixel(const RgbImage& im, int x, int y) {
  const std::size_t i = (static_cast<std::size_t>(y) * im.width + x) * 3;
  return {im.pixels[i], im.pixels[i + 1], im.pixels[i + 2]};
}

inline Rgb pixel_at(const RgbImage& im, const Eigen::Vector2d& p) {
  return pixel(im, static_cast<int>(std::floor(p.x())), static_cast<int>(std::floor(p.y())));
}

inline int count_not(const RgbImage& im, Rgb bg) {
  int n = 0;
  for (int y = 0; y < im.height; ++y) {
    for (int x = 0; x < im.width; ++x) n += pixel(im, x, y) != bg;
  }
  return n;
}

inline int brightness(Rgb c) { return c.r + c.g + c.b; }

inline const std::vector<View> kAllViews = {View::kLeft,   View::kRight, View::kTop,
                                            View::kBottom, View::kFront, View::kBack};

inline std::vector<Rgb> colour_by(const mesh::TriangleMesh& m, Rgb (*f)(const Eigen::Vector3d&)) {
  std::vector<Rgb> c;
  for (const auto& v : m.vertices) c.push_back(f(v));
  return c;
}

}  // namespace brainmatch::render::test
