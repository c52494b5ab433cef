#include "brainmatch/testing/shapes.h"

#include <Eigen/Geometry>
#include <cmath>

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

}  // namespace brainmatch::shapes
