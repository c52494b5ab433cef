#pragma once
// Meshes with known pictures (icosphere, torus) and pixel probes shared by the render tests.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "brainmatch/render/render.h"

namespace brainmatch::render::test {

// Icosahedron subdivided `levels` times, projected to a sphere; faces CCW seen from outside.
inline mesh::TriangleMesh icosphere(int levels, double radius) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  mesh::TriangleMesh m;
  m.vertices = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  m.faces = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
             {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    const auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.vertices.push_back(0.5 * (m.vertices[a] + m.vertices[b]));
      return mid[key] = m.vertex_count() - 1;
    };
    std::vector<std::array<int, 3>> faces;
    for (const auto& f : m.faces) {
      const int ab = midpoint(f[0], f[1]), bc = midpoint(f[1], f[2]), ca = midpoint(f[2], f[0]);
      faces.push_back({f[0], ab, ca});
      faces.push_back({f[1], bc, ab});
      faces.push_back({f[2], ca, bc});
      faces.push_back({ab, bc, ca});
    }
    m.faces = std::move(faces);
  }
  for (auto& v : m.vertices) v = radius * v.normalized();
  return m;
}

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
