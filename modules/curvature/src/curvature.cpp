#include "brainmatch/curvature/curvature.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace brainmatch::curvature {

std::string class_name(SurfaceClass c) {
  switch (c) {
    case SurfaceClass::kConvexHyperbolic:
      return "convex-hyperbolic";
    case SurfaceClass::kConvexElliptic:
      return "convex-elliptic";
    case SurfaceClass::kConcaveHyperbolic:
      return "concave-hyperbolic";
    case SurfaceClass::kConcaveElliptic:
      return "concave-elliptic";
  }
  return "unknown";
}

Rgb class_colour(SurfaceClass c) {
  switch (c) {
    case SurfaceClass::kConvexHyperbolic:
      return {0, 170, 0};  // green
    case SurfaceClass::kConvexElliptic:
      return {235, 210, 0};  // yellow
    case SurfaceClass::kConcaveHyperbolic:
      return {30, 60, 220};  // blue
    case SurfaceClass::kConcaveElliptic:
      return {220, 20, 20};  // red
  }
  return {128, 128, 128};
}

namespace {

// Cotangent of the angle between u and v, clamped so slivers cannot dominate the sums.
double cotangent(const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
  constexpr double kMax = 1e4;
  const double s = u.cross(v).norm();
  const double c = u.dot(v);
  if (s * kMax <= std::abs(c)) return c >= 0 ? kMax : -kMax;
  return c / s;
}

double angle(const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

}  // namespace

Curvature compute_curvature(const mesh::TriangleMesh& m) {
  const std::size_t n = m.vertices.size();
  Curvature c;
  c.normals.assign(n, Eigen::Vector3d::Zero());
  std::vector<Eigen::Vector3d> kdir(n, Eigen::Vector3d::Zero());
  std::vector<double> angle_sum(n, 0.0);
  c.area.assign(n, 0.0);
  for (const auto& f : m.faces) {
    const Eigen::Vector3d* p[3] = {&m.vertices[f[0]], &m.vertices[f[1]], &m.vertices[f[2]]};
    const Eigen::Vector3d normal = (*p[1] - *p[0]).cross(*p[2] - *p[0]);
    const double double_area = normal.norm();
    const Eigen::Vector3d unit =
        double_area > 0 ? Eigen::Vector3d(normal / double_area) : Eigen::Vector3d::Zero();
    double theta[3], cot[3];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d u = *p[(k + 1) % 3] - *p[k], v = *p[(k + 2) % 3] - *p[k];
      theta[k] = angle(u, v);
      cot[k] = cotangent(u, v);
    }
    for (int k = 0; k < 3; ++k) {
      const int i = f[k], j = f[(k + 1) % 3], l = f[(k + 2) % 3];
      angle_sum[i] += theta[k];
      c.normals[i] += theta[k] * unit;
      // Edge (j, l) is opposite corner k.
      kdir[j] += cot[k] * (m.vertices[l] - m.vertices[j]);
      kdir[l] += cot[k] * (m.vertices[j] - m.vertices[l]);
    }
    // Meyer et al.'s mixed area.
    const double area = 0.5 * double_area;
    const bool obtuse = theta[0] > M_PI / 2 || theta[1] > M_PI / 2 || theta[2] > M_PI / 2;
    for (int k = 0; k < 3; ++k) {
      const int i = f[k];
      if (!obtuse) {
        const double e1 = (*p[(k + 1) % 3] - *p[k]).squaredNorm();  // opposite corner k+2
        const double e2 = (*p[(k + 2) % 3] - *p[k]).squaredNorm();  // opposite corner k+1
        c.area[i] += (e1 * cot[(k + 2) % 3] + e2 * cot[(k + 1) % 3]) / 8.0;
      } else {
        c.area[i] += theta[k] > M_PI / 2 ? area / 2 : area / 4;
      }
    }
  }
  c.kdir_dot_normal.resize(n);
  c.angle_deficit.resize(n);
  c.mean.resize(n);
  c.gaussian.resize(n);
  c.classes.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double len = c.normals[i].norm();
    if (len > 0) c.normals[i] /= len;
    c.kdir_dot_normal[i] = kdir[i].dot(c.normals[i]);
    c.angle_deficit[i] = 2 * M_PI - angle_sum[i];
    const double a = std::max(c.area[i], 1e-12);
    c.mean[i] = -c.kdir_dot_normal[i] / (4 * a);
    c.gaussian[i] = c.angle_deficit[i] / a;
    const bool convex = c.kdir_dot_normal[i] <= 0;
    const bool elliptic = c.angle_deficit[i] > 0;
    c.classes[i] = convex ? (elliptic ? SurfaceClass::kConvexElliptic : SurfaceClass::kConvexHyperbolic)
                          : (elliptic ? SurfaceClass::kConcaveElliptic : SurfaceClass::kConcaveHyperbolic);
  }
  return c;
}

}  // namespace brainmatch::curvature
