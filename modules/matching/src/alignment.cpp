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
  if (prune_after < 1) throw InvalidInputError("alignment: prune_after must be at least 1");
  if (!(prune_ratio >= 0 && prune_ratio <= 1))
    throw InvalidInputError("alignment: prune_ratio must lie in [0, 1]");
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
  bool finished = false;  //!< converged, or a solve failed: no further iteration
};

// One start's ICP, resumable: run(n) iterates until n iterations in all, so that the starts can
// be compared part way (the state carried between iterations is kept here).
class Icp {
 public:
  Icp(const std::vector<Eigen::Vector3d>& sample, const std::vector<Eigen::Vector3d>& sample_normals,
      const OrientedPoints& fixed, const NearestPoints& tree, const Similarity& start,
      const AlignmentOptions& o)
      : sample_(sample),
        sample_normals_(sample_normals),
        fixed_(fixed),
        tree_(tree),
        o_(o),
        params_(start),
        order_(sample.size()),
        match_(sample.size()),
        last_x_(sample.size()),
        last_d2_(sample.size(), -1.0) {
    out_.transform = start;
  }

  const IcpOutcome& run(int iterations);
  const IcpOutcome& outcome() const { return out_; }

 private:
  const std::vector<Eigen::Vector3d>& sample_;
  const std::vector<Eigen::Vector3d>& sample_normals_;
  const OrientedPoints& fixed_;
  const NearestPoints& tree_;
  const AlignmentOptions& o_;
  SimilarityParameters params_;
  std::vector<std::pair<double, int>> order_;
  std::vector<int> match_;
  // Each sample's previous position and nearest distance bound its next search (the same
  // nearest point): the transform moves little from one iteration to the next.
  std::vector<Eigen::Vector3d> last_x_;
  std::vector<double> last_d2_;
  int done_ = 0;  // iterations run, usable or not
  IcpOutcome out_;
};

const IcpOutcome& Icp::run(int iterations) {
  for (; done_ < iterations && !out_.finished; ++done_) {
    const Similarity cur = params_.similarity();
    // Correspondences: nearest fixed point; pairs whose normals disagree are dropped, then
    // the farthest (1 - trim) of the rest.
    std::size_t kept = 0;
    for (std::size_t i = 0; i < sample_.size(); ++i) {
      const Eigen::Vector3d x = cur.apply(sample_[i]);
      unsigned j = 0;
      double d2 = 0;
      tree_.nearest_from(x, last_x_[i], last_d2_[i], 1, &j, &d2);
      last_x_[i] = x;
      last_d2_[i] = d2;
      match_[i] = static_cast<int>(j);
      if (fixed_.normals[j].dot(cur.apply_direction(sample_normals_[i])) < 0.3) continue;
      order_[kept++] = {d2, static_cast<int>(i)};
    }
    if (kept < 10) {
      out_.finished = true;
      break;
    }
    const std::size_t keep =
        std::max<std::size_t>(10, static_cast<std::size_t>(o_.trim_fraction * static_cast<double>(kept)));
    std::nth_element(order_.begin(), order_.begin() + static_cast<long>(keep - 1),
                     order_.begin() + static_cast<long>(kept));
    ceres::Problem problem;
    double ss = 0;
    for (std::size_t r = 0; r < keep; ++r) {
      const int i = order_[r].second;
      ss += order_[r].first;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PairCost, 4, 3, 1, 3>(new PairCost(
                                   sample_[i], fixed_.points[match_[i]], fixed_.normals[match_[i]], 0.1)),
                               new ceres::HuberLoss(o_.huber_mm), params_.aa, &params_.log_scale, params_.t);
    }
    if (!o_.fit_scale) problem.SetParameterBlockConstant(&params_.log_scale);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = 10;
    so.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      out_.finished = true;
      break;
    }
    out_.usable = true;
    out_.trimmed_rms = std::sqrt(ss / static_cast<double>(keep));
    out_.iterations = done_ + 1;
    const Similarity next = params_.similarity();
    double move = 0;
    for (std::size_t i = 0; i < sample_.size(); i += 97)
      move = std::max(move, (next.apply(sample_[i]) - cur.apply(sample_[i])).norm());
    if (move < 0.01) out_.finished = true;
  }
  out_.transform = params_.similarity();
  return out_;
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
  if (o.initial) starts.resize(1);
  // The starts are independent: each runs on its own thread (up to o.threads). They stop at
  // o.prune_after iterations, are scored, and those scoring below o.prune_ratio of the best are
  // left there; the rest go on to o.max_iterations. The decisions and the final choice are taken
  // in start order from the scores alone, so they do not depend on the thread count.
  std::vector<Icp> icp;
  icp.reserve(starts.size());
  for (const Eigen::Vector3d& deg : starts) {
    const double angle = deg.norm() * M_PI / 180.0;
    Similarity start;
    start.rotation = angle > 0 ? Eigen::AngleAxisd(angle, deg.normalized()).toRotationMatrix()
                               : Eigen::Matrix3d::Identity();
    start.scale = scale0;
    start.translation = cf - scale0 * (start.rotation * cm);
    if (o.initial) start = *o.initial;
    icp.emplace_back(sample, sample_normals, fixed, tree, start, o);
  }
  const std::size_t n = starts.size();
  std::vector<double> score(n, 0.0);
  std::vector<char> going(n, 1), stopped(n, 0);
  const auto run_to = [&](int iterations) {
    std::vector<std::function<void()>> jobs;
    for (std::size_t k = 0; k < n; ++k) {
      if (!going[k]) continue;
      jobs.emplace_back([&, k, iterations] {
        const IcpOutcome& r = icp[k].run(iterations);
        if (r.usable && !o.score) score[k] = default_score(r.transform);
      });
    }
    run_jobs(jobs, o.score ? 1 : o.threads);  // a caller's score need not be thread-safe
    if (o.score) {
      for (std::size_t k = 0; k < n; ++k) {
        const IcpOutcome& r = icp[k].outcome();
        if (going[k] && r.usable) score[k] = o.score(r.transform);
      }
    }
  };
  const bool prune = n > 1 && o.prune_ratio > 0 && o.prune_after < o.max_iterations;
  run_to(prune ? o.prune_after : o.max_iterations);
  if (prune) {
    double lead = -std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < n; ++k)
      if (icp[k].outcome().usable) lead = std::max(lead, score[k]);
    for (std::size_t k = 0; k < n; ++k) {
      const IcpOutcome& r = icp[k].outcome();
      if (r.finished) going[k] = 0;
      if (r.usable && !r.finished && score[k] < o.prune_ratio * lead) {
        going[k] = 0;
        stopped[k] = 1;
      }
    }
    run_to(o.max_iterations);
  }
  double best = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < n; ++k) {
    const IcpOutcome& r = icp[k].outcome();
    if (!r.usable) continue;
    AlignmentStart s;
    s.start_axis_angle_deg = starts[k];
    s.transform = r.transform;
    s.trimmed_rms_mm = r.trimmed_rms;
    s.iterations = r.iterations;
    s.stopped_early = stopped[k] != 0;
    s.score = score[k];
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
