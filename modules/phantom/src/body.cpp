// The phantom's body: an ellipsoid with a smooth shape, its level set, distance and normal.
#include <cmath>

#include "detail.h"

namespace brainmatch::phantom::detail {

constexpr int kShapeTerms = 9;

void shape_monomials(const Vector3d& u, double* m, Vector3d* grad) {
  const double x = u.x(), y = u.y(), z = u.z();
  const double c = 3.0 * std::sqrt(3.0);
  m[0] = x;
  m[1] = y;
  m[2] = z;
  m[3] = x * y;
  m[4] = y * z;
  m[5] = z * x;
  m[6] = x * x - y * y;
  m[7] = 0.5 * (3.0 * z * z - 1.0);
  m[8] = c * x * y * z;
  if (grad == nullptr) return;
  grad[0] = {1, 0, 0};
  grad[1] = {0, 1, 0};
  grad[2] = {0, 0, 1};
  grad[3] = {y, x, 0};
  grad[4] = {0, z, y};
  grad[5] = {z, 0, x};
  grad[6] = {2 * x, -2 * y, 0};
  grad[7] = {0, 0, 3 * z};
  grad[8] = {c * y * z, c * x * z, c * x * y};
}

double shape_eps(const BodyParams& body, const Vector3d& u) {
  double m[kShapeTerms];
  shape_monomials(u, m, nullptr);
  double e = 0;
  for (int i = 0; i < kShapeTerms; ++i) e += body.shape[i] * m[i];
  return e;
}

//! G(p) = k(p) / (1 + eps(p/|p|)) - 1 and its gradient.
double body_level(const BodyParams& body, const Vector3d& p, Vector3d* gradient) {
  const Vector3d& a = body.semi_axes_mm;
  const double r = p.norm();
  if (r < 1e-9) {
    *gradient = Vector3d::Zero();
    return -1.0;
  }
  const Vector3d u = p / r;
  double m[kShapeTerms];
  Vector3d gm[kShapeTerms];
  shape_monomials(u, m, gm);
  double eps = 0;
  Vector3d geps_u = Vector3d::Zero();
  for (int i = 0; i < kShapeTerms; ++i) {
    eps += body.shape[i] * m[i];
    geps_u += body.shape[i] * gm[i];
  }
  const Vector3d geps = (geps_u - u * u.dot(geps_u)) / r;
  const Vector3d q = p.cwiseQuotient(a);
  const double k = q.norm();
  const Vector3d gk = q.cwiseQuotient(a) / k;
  const double s = 1.0 + eps;
  *gradient = gk / s - (k / (s * s)) * geps;
  return k / s - 1.0;
}

Vector3d tangential(const Vector3d& v, const Vector3d& n) { return (v - n * n.dot(v)).normalized(); }

}  // namespace brainmatch::phantom::detail

namespace brainmatch::phantom {

using namespace detail;

double body_signed_distance(const BodyParams& body, const Eigen::Vector3d& p) {
  Vector3d g;
  const double level = body_level(body, p, &g);
  const double n = g.norm();
  if (n < 1e-12) return -body.semi_axes_mm.minCoeff();
  return level / n;
}

Eigen::Vector3d body_normal(const BodyParams& body, const Eigen::Vector3d& p) {
  Vector3d g;
  body_level(body, p, &g);
  const double n = g.norm();
  return n < 1e-12 ? Vector3d::UnitZ() : Vector3d(g / n);
}

double fissure_distance(const BodyParams& body, const Eigen::Vector3d& p) {
  const double y_open = 0.45 * body.semi_axes_mm.y(), z_floor = -0.2 * body.semi_axes_mm.z();
  const double in_plane = std::max(0.0, std::min(z_floor - p.z(), y_open - std::abs(p.y())));
  return std::hypot(p.x(), in_plane);
}

Eigen::Vector3d project_to_body(const BodyParams& body, const Eigen::Vector3d& p) {
  const double r = p.norm();
  const Vector3d u = r > 1e-12 ? Vector3d(p / r) : Vector3d::UnitZ();
  const double rho = (1.0 + shape_eps(body, u)) / u.cwiseQuotient(body.semi_axes_mm).norm();
  return rho * u;
}

}  // namespace brainmatch::phantom
