#include "brainmatch/testing/shapes.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

namespace brainmatch::shapes {

volume::VolumeGeometry oblique_geometry(const std::array<int, 3>& size, const Eigen::Vector3d& spacing,
                                        const Eigen::Matrix3d& rot, const Eigen::Vector3d& centre) {
  volume::VolumeGeometry g;
  g.size = size;
  const Eigen::Matrix3d linear = rot * spacing.asDiagonal();
  g.voxel_to_ras.topLeftCorner<3, 3>() = linear;
  const Eigen::Vector3d mid((size[0] - 1) / 2.0, (size[1] - 1) / 2.0, (size[2] - 1) / 2.0);
  g.voxel_to_ras.topRightCorner<3, 1>() = centre - linear * mid;
  return g;
}

Eigen::Matrix3d rotation(double degrees, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
}

volume::Volume sample(const volume::VolumeGeometry& geometry,
                      const std::function<double(const Eigen::Vector3d&)>& field) {
  volume::Volume v;
  v.geometry = geometry;
  v.voxels.resize(geometry.voxel_count());
  for (int k = 0; k < geometry.size[2]; ++k)
    for (int j = 0; j < geometry.size[1]; ++j)
      for (int i = 0; i < geometry.size[0]; ++i)
        v.at(i, j, k) = static_cast<float>(field(geometry.to_world(Eigen::Vector3d(i, j, k))));
  return v;
}

double sphere_field(const Eigen::Vector3d& p, const Eigen::Vector3d& centre, double radius) {
  return radius - (p - centre).norm();
}

double torus_field(const Eigen::Vector3d& p, const Eigen::Vector3d& centre, const Eigen::Vector3d& axis,
                   double R, double r) {
  const Eigen::Vector3d a = axis.normalized();
  const Eigen::Vector3d d = p - centre;
  const double h = d.dot(a);
  const double rho = (d - h * a).norm();
  return r - std::hypot(rho - R, h);
}

mesh::TriangleMesh grid_mesh(int n) {
  mesh::TriangleMesh m;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) m.vertices.emplace_back(x, y, 0.0);
  for (int y = 0; y + 1 < n; ++y) {
    for (int x = 0; x + 1 < n; ++x) {
      const int a = y * n + x;
      m.faces.push_back({a, a + 1, a + n + 1});
      m.faces.push_back({a, a + n + 1, a + n});
    }
  }
  return m;
}

mesh::TriangleMesh icosphere(int levels, double radius) {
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

}  // namespace brainmatch::shapes
