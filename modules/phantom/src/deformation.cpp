// The known deformation: rigid motion plus Gaussian radial basis functions, and its inverse.
#include <algorithm>
#include <cmath>

#include "detail.h"

namespace brainmatch::phantom::detail {

Vector3d rbf_sum(const DeformationParams& d, const Vector3d& p) {
  Vector3d u = Vector3d::Zero();
  const double inv = 1.0 / (2.0 * d.sigma_mm * d.sigma_mm);
  for (std::size_t i = 0; i < d.rbf_centres.size(); ++i) {
    u += d.rbf_weights[i] * std::exp(-(p - d.rbf_centres[i]).squaredNorm() * inv);
  }
  return u;
}

Matrix3d rbf_jacobian(const DeformationParams& d, const Vector3d& p) {
  Matrix3d j = Matrix3d::Zero();
  const double s2 = d.sigma_mm * d.sigma_mm;
  for (std::size_t i = 0; i < d.rbf_centres.size(); ++i) {
    const Vector3d r = p - d.rbf_centres[i];
    const double g = std::exp(-r.squaredNorm() / (2.0 * s2));
    j -= (g / s2) * d.rbf_weights[i] * r.transpose();
  }
  return j;
}

Vector3d invert_from(const DeformationParams& d, const Vector3d& x, Vector3d p, double tol) {
  const Vector3d base = x - d.translation - d.rotation_centre;
  for (int it = 0; it < 200; ++it) {
    const Vector3d next = d.rotation_centre + d.rotation.transpose() * (base - rbf_sum(d, p));
    const double step = (next - p).norm();
    p = next;
    if (step < tol) break;
  }
  return p;
}

//! Template points of the head (body plus grey and CSF) on a 3 mm lattice.
std::vector<Vector3d> head_samples(const BodyParams& body, double outer) {
  std::vector<Vector3d> pts;
  const Vector3d ext = body.semi_axes_mm * (1.0 + kShapeAmplitude) + Vector3d::Constant(outer + 3);
  const double h = 3.0;
  for (double z = -ext.z(); z <= ext.z(); z += h)
    for (double y = -ext.y(); y <= ext.y(); y += h)
      for (double x = -ext.x(); x <= ext.x(); x += h) {
        const Vector3d p(x, y, z);
        if (body_signed_distance(body, p) <= outer) pts.push_back(p);
      }
  return pts;
}

DeformationParams make_deformation(const PhantomOptions& o, const BodyParams& body, double outer) {
  Rng rng(o.seed, Stream::kDeformation);
  // Every draw is made whatever deform_mm is, so the stream stays aligned.
  const Vector3d axis = rng.unit_vector();
  const double rot_fraction = rng.signed_uniform(0.5, 0.95);
  const Vector3d t_dir = rng.unit_vector();
  const double t_fraction = rng.uniform(0.5, 0.95);
  DeformationParams d;
  d.sigma_mm = kRbfSigma;
  if (o.deform_mm <= 0) return d;
  const auto samples = head_samples(body, outer);
  double r_perp = 0;
  for (const auto& p : samples) r_perp = std::max(r_perp, (p - axis * axis.dot(p)).norm());
  const double rot_disp = 0.25 * std::abs(rot_fraction) * o.deform_mm;
  const double angle =
      2.0 * std::asin(std::min(1.0, rot_disp / (2.0 * r_perp))) * (rot_fraction < 0 ? -1 : 1);
  d.rotation = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  d.translation = 0.25 * t_fraction * o.deform_mm * t_dir;

  DeformationParams best;
  double best_lip = kInf;
  for (int attempt = 0; attempt < 50; ++attempt) {
    DeformationParams c = d;
    for (int i = 0; i < kRbfCount; ++i) {
      Vector3d q;
      do {
        q = Rng::draw3([&rng] { return rng.uniform(-1, 1); });
      } while (q.squaredNorm() > 1.0);
      c.rbf_centres.push_back(0.8 * q.cwiseProduct(body.semi_axes_mm));
      c.rbf_weights.push_back(Rng::draw3([&rng] { return rng.normal(); }));
    }
    double umax = 0;
    for (const auto& p : samples) umax = std::max(umax, rbf_sum(c, p).norm());
    const double scale = 0.5 * o.deform_mm / umax;
    for (auto& w : c.rbf_weights) w *= scale;
    double lip = 0;
    for (const auto& p : samples) lip = std::max(lip, rbf_jacobian(c, p).norm());
    if (lip < best_lip) {
      best_lip = lip;
      best = c;
    }
    if (lip <= kMaxLipschitz) break;
  }
  best.lipschitz = best_lip;
  for (const auto& p : samples) {
    best.rigid_max_mm = std::max(
        best.rigid_max_mm,
        (best.rotation * (p - best.rotation_centre) + best.rotation_centre + best.translation - p).norm());
    best.nonlinear_max_mm = std::max(best.nonlinear_max_mm, rbf_sum(best, p).norm());
  }
  return best;
}

}  // namespace brainmatch::phantom::detail

namespace brainmatch::phantom {

using namespace detail;

Eigen::Vector3d apply_deformation(const DeformationParams& deformation, const Eigen::Vector3d& p) {
  const DeformationParams& d = deformation;
  return d.rotation * (p - d.rotation_centre) + d.rotation_centre + d.translation + rbf_sum(d, p);
}

Eigen::Vector3d invert_deformation(const DeformationParams& deformation, const Eigen::Vector3d& x,
                                   double tolerance_mm) {
  const DeformationParams& d = deformation;
  return invert_from(d, x,
                     d.rotation_centre + d.rotation.transpose() * (x - d.translation - d.rotation_centre),
                     tolerance_mm);
}

}  // namespace brainmatch::phantom
