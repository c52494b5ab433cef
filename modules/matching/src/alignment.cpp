#include "brainmatch/matching/alignment.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>

#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/matching/nearest.h"
#include "similarity_parameters.h"

namespace brainmatch::matching {

Similarity Similarity::inverse() const {
  Similarity s;
  s.rotation = rotation.transpose();
  s.scale = 1.0 / scale;
  s.translation = -s.scale * (s.rotation * translation);
  return s;
}

Eigen::Matrix4d Similarity::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Similarity Similarity::from_matrix(const Eigen::Matrix4d& m) {
  const Eigen::Matrix3d a = m.topLeftCorner<3, 3>();
  const double det = a.determinant();
  Similarity s;
  s.scale = std::cbrt(det);
  if (!(det > 0) || !std::isfinite(det) || m.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
    throw InvalidInputError(
        "similarity: the 4x4 matrix is not a similarity (positive scale times a rotation)");
  s.rotation = a / s.scale;
  if (!(s.rotation.transpose() * s.rotation).isApprox(Eigen::Matrix3d::Identity(), 1e-6))
    throw InvalidInputError("similarity: the 4x4 matrix has shear or anisotropic scale, not a similarity");
  s.translation = m.topRightCorner<3, 1>();
  return s;
}

void AlignmentOptions::validate() const {
  if (samples < 10) throw InvalidInputError("alignment: samples must be at least 10");
  if (max_iterations < 1) throw InvalidInputError("alignment: max_iterations must be at least 1");
  if (!(trim_fraction > 0.1 && trim_fraction <= 1.0))
    throw InvalidInputError("alignment: trim_fraction must lie in (0.1, 1]");
  if (!(huber_mm > 0)) throw InvalidInputError("alignment: huber_mm must be positive");
}

namespace {

// Point-to-plane residual of one pair, plus a weak point-to-point term that keeps the
// tangential drift in check: parameters angle-axis (3), log scale (1), translation (3).
struct PairCost {
  PairCost(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Eigen::Vector3d& n, double tangential)
      : p_(p), q_(q), n_(n), tangential_(tangential) {}

  template <typename T>
  bool operator()(const T* const aa, const T* const log_scale, const T* const t, T* residual) const {
    T d[3];
    similarity_difference(aa, log_scale, t, p_, q_, d);
    residual[0] = d[0] * T(n_[0]) + d[1] * T(n_[1]) + d[2] * T(n_[2]);
    for (int k = 0; k < 3; ++k) residual[1 + k] = T(tangential_) * d[k];
    return true;
  }

  Eigen::Vector3d p_, q_, n_;
  double tangential_;
};

Eigen::Vector3d mean_of(const std::vector<Eigen::Vector3d>& p) {
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const auto& x : p) m += x;
  return m / static_cast<double>(p.size());
}

double rms_radius(const std::vector<Eigen::Vector3d>& p, const Eigen::Vector3d& c) {
  double s = 0;
  for (const auto& x : p) s += (x - c).squaredNorm();
  return std::sqrt(s / static_cast<double>(p.size()));
}

struct IcpOutcome {
  Similarity transform;
  double trimmed_rms = 0;
  int iterations = 0;
  bool usable = false;
};

IcpOutcome run_icp(const std::vector<Eigen::Vector3d>& sample,
                   const std::vector<Eigen::Vector3d>& sample_normals, const OrientedPoints& fixed,
                   const NearestPoints& tree, const Similarity& start, const AlignmentOptions& o) {
  IcpOutcome out;
  SimilarityParameters params(start);
  std::vector<std::pair<double, int>> order(sample.size());
  std::vector<int> match(sample.size());
  // Each sample's previous position and nearest distance bound its next search (the same
  // nearest point): the transform moves little from one iteration to the next.
  std::vector<Eigen::Vector3d> last_x(sample.size());
  std::vector<double> last_d2(sample.size(), -1.0);
  for (int it = 0; it < o.max_iterations; ++it) {
    const Similarity cur = params.similarity();
    // Correspondences: nearest fixed point; pairs whose normals disagree are dropped, then
    // the farthest (1 - trim) of the rest.
    std::size_t kept = 0;
    for (std::size_t i = 0; i < sample.size(); ++i) {
      const Eigen::Vector3d x = cur.apply(sample[i]);
      unsigned j = 0;
      double d2 = 0;
      tree.nearest_from(x, last_x[i], last_d2[i], 1, &j, &d2);
      last_x[i] = x;
      last_d2[i] = d2;
      match[i] = static_cast<int>(j);
      if (fixed.normals[j].dot(cur.apply_direction(sample_normals[i])) < 0.3) continue;
      order[kept++] = {d2, static_cast<int>(i)};
    }
    if (kept < 10) break;
    const std::size_t keep =
        std::max<std::size_t>(10, static_cast<std::size_t>(o.trim_fraction * static_cast<double>(kept)));
    std::nth_element(order.begin(), order.begin() + static_cast<long>(keep - 1),
                     order.begin() + static_cast<long>(kept));
    ceres::Problem problem;
    double ss = 0;
    for (std::size_t r = 0; r < keep; ++r) {
      const int i = order[r].second;
      ss += order[r].first;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PairCost, 4, 3, 1, 3>(new PairCost(
                                   sample[i], fixed.points[match[i]], fixed.normals[match[i]], 0.1)),
                               new ceres::HuberLoss(o.huber_mm), params.aa, &params.log_scale, params.t);
    }
    if (!o.fit_scale) problem.SetParameterBlockConstant(&params.log_scale);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = 10;
    so.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    if (!summary.IsSolutionUsable()) break;
    out.usable = true;
    out.trimmed_rms = std::sqrt(ss / static_cast<double>(keep));
    out.iterations = it + 1;
    const Similarity next = params.similarity();
    double move = 0;
    for (std::size_t i = 0; i < sample.size(); i += 97)
      move = std::max(move, (next.apply(sample[i]) - cur.apply(sample[i])).norm());
    if (move < 0.01) break;
  }
  out.transform = params.similarity();
  return out;
}

// Share of `sample` carried by `s` within 2 mm of a fixed point whose normal agrees (dot > 0.8).
double agreement(const NearestPoints& tree, const std::vector<Eigen::Vector3d>& fixed_normals,
                 const std::vector<Eigen::Vector3d>& sample, const std::vector<Eigen::Vector3d>& sample_normals,
                 const Similarity& s) {
  int good = 0;
  for (std::size_t i = 0; i < sample.size(); ++i) {
    const auto [j, d2] = tree.nearest(s.apply(sample[i]));
    if (d2 <= 4.0 && fixed_normals[j].dot(s.apply_direction(sample_normals[i])) > 0.8) ++good;
  }
  return static_cast<double>(good) / static_cast<double>(sample.size());
}

// Every stride-th point of `from` (at most about `count` of them) and its normal.
void strided_sample(const OrientedPoints& from, int count, std::vector<Eigen::Vector3d>* points,
                    std::vector<Eigen::Vector3d>* normals) {
  const std::size_t stride = std::max<std::size_t>(1, from.points.size() / static_cast<std::size_t>(count));
  for (std::size_t i = 0; i < from.points.size(); i += stride) {
    points->push_back(from.points[i]);
    normals->push_back(from.normals[i]);
  }
}

}  // namespace

double surface_agreement(const OrientedPoints& moving, const OrientedPoints& fixed, const Similarity& s,
                         int samples) {
  for (const auto* side : {&moving, &fixed}) {
    if (side->points.empty() || side->normals.size() != side->points.size())
      throw InvalidInputError("surface agreement: a surface needs points, each with a normal");
  }
  const NearestPoints tree(fixed.points);
  std::vector<Eigen::Vector3d> sample, sample_normals;
  strided_sample(moving, std::max(1, samples), &sample, &sample_normals);
  return agreement(tree, fixed.normals, sample, sample_normals, s);
}

AlignmentResult align_surfaces(const OrientedPoints& moving, const OrientedPoints& fixed,
                               const AlignmentOptions& o) {
  o.validate();
  for (const auto* s : {&moving, &fixed}) {
    if (s->points.size() < 10 || s->normals.size() != s->points.size())
      throw InvalidInputError("alignment: a surface needs at least 10 points, each with a normal");
  }
  const NearestPoints tree(fixed.points);
  std::vector<Eigen::Vector3d> sample, sample_normals;
  strided_sample(moving, o.samples, &sample, &sample_normals);
  const Eigen::Vector3d cm = mean_of(moving.points), cf = mean_of(fixed.points);
  const double scale0 = o.fit_scale ? rms_radius(fixed.points, cf) / rms_radius(moving.points, cm) : 1.0;
  std::vector<Eigen::Vector3d> starts{Eigen::Vector3d::Zero()};
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {1.0, -1.0}) {
      Eigen::Vector3d a = Eigen::Vector3d::Zero();
      a[axis] = sign * o.start_rotation_deg;
      starts.push_back(a);
    }
  }
  const auto default_score = [&](const Similarity& s) {
    return agreement(tree, fixed.normals, sample, sample_normals, s);
  };
  AlignmentResult result;
  double best = -std::numeric_limits<double>::infinity();
  if (o.initial) starts.resize(1);
  // The starts are independent: each runs on its own thread (up to o.threads), then they are
  // taken in start order, so the choice does not depend on the thread count.
  std::vector<IcpOutcome> icp(starts.size());
  std::vector<double> score(starts.size(), 0.0);
  std::vector<std::function<void()>> jobs;
  for (std::size_t k = 0; k < starts.size(); ++k) {
    jobs.emplace_back([&, k] {
      const Eigen::Vector3d& deg = starts[k];
      const double angle = deg.norm() * M_PI / 180.0;
      Similarity start;
      start.rotation = angle > 0 ? Eigen::AngleAxisd(angle, deg.normalized()).toRotationMatrix()
                                 : Eigen::Matrix3d::Identity();
      start.scale = scale0;
      start.translation = cf - scale0 * (start.rotation * cm);
      if (o.initial) start = *o.initial;
      icp[k] = run_icp(sample, sample_normals, fixed, tree, start, o);
      if (icp[k].usable && !o.score) score[k] = default_score(icp[k].transform);
    });
  }
  run_jobs(jobs, o.score ? 1 : o.threads);  // a caller's score need not be thread-safe
  for (std::size_t k = 0; k < starts.size(); ++k) {
    if (!icp[k].usable) continue;
    AlignmentStart s;
    s.start_axis_angle_deg = starts[k];
    s.transform = icp[k].transform;
    s.trimmed_rms_mm = icp[k].trimmed_rms;
    s.iterations = icp[k].iterations;
    s.score = o.score ? o.score(icp[k].transform) : score[k];
    result.starts.push_back(s);
    if (s.score > best) {  // strict: ties keep the earlier start, so the choice is deterministic
      best = s.score;
      result.chosen = static_cast<int>(result.starts.size()) - 1;
      result.transform = s.transform;
    }
  }
  if (result.starts.empty()) throw SolverError("alignment: no ICP start gave a usable Ceres solution");
  return result;
}

}  // namespace brainmatch::matching
