#include "graph_solver.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

#include "brainmatch/core/error.h"

namespace brainmatch::matching::detail {

namespace {

using Block = Eigen::Matrix<double, 12, 12>;

// Parameter layout: node k holds x[12k + i + 3c] = A_k(i, c) for c < 3 and t_k(i) for c = 3,
// so a carried point's coefficients (w (y - g_k), w) act on every row i alike; the offset is
// the last entry.
class Solver {
 public:
  explicit Solver(const GraphProblem& p)
      : p_(p),
        nn_(static_cast<int>(p.nodes.size())),
        dim_(12 * static_cast<Eigen::Index>(p.nodes.size()) + 1) {
    coef_.resize(p.influence_node.size());
    base_.resize(p.terms.size());
    for (std::size_t t = 0; t < p.terms.size(); ++t) {
      const GraphTerm& term = p.terms[t];
      Eigen::Vector3d base = Eigen::Vector3d::Zero();
      for (int e = term.first; e < term.first + term.count; ++e) {
        const int k = p.influence_node[static_cast<std::size_t>(e)];
        if (k < 0 || k >= nn_)
          throw InvalidInputError("deformation solve: a term names a node that is not there");
        const double w = p.influence_weight[static_cast<std::size_t>(e)];
        const Eigen::Vector3d d = w * (term.y - p.nodes[static_cast<std::size_t>(k)]);
        coef_[static_cast<std::size_t>(e)] = {d[0], d[1], d[2], w};
        base += w * p.nodes[static_cast<std::size_t>(k)];
      }
      base_[t] = base - term.q;  // x - q = z(params) + base_
      has_offset_ = has_offset_ || (term.plane && term.offset);
    }
    for (const auto& [j, k] : p.edges)
      if (j < 0 || k < 0 || j >= nn_ || k >= nn_)
        throw InvalidInputError("deformation solve: an edge names a node that is not there");
    scale_.assign(p.terms.size(), 0.0);
  }

  Eigen::Index dim() const { return dim_; }

  // z = sum_e (V_k c_e + w_e v_tk) of a term's nodes, for the parameter vector v.
  Eigen::Vector3d carried(const GraphTerm& t, const double* v) const {
    Eigen::Vector3d z = Eigen::Vector3d::Zero();
    for (int e = t.first; e < t.first + t.count; ++e) {
      const double* vk = v + 12 * p_.influence_node[static_cast<std::size_t>(e)];
      const auto& c = coef_[static_cast<std::size_t>(e)];
      for (int i = 0; i < 3; ++i)
        z[i] += vk[i] * c[0] + vk[i + 3] * c[1] + vk[i + 6] * c[2] + vk[i + 9] * c[3];
    }
    return z;
  }
  // out += the term's nodes' share of h (the residual's derivative times its weight).
  void scatter(const GraphTerm& t, const Eigen::Vector3d& h, double* out) const {
    for (int e = t.first; e < t.first + t.count; ++e) {
      double* ok = out + 12 * p_.influence_node[static_cast<std::size_t>(e)];
      const auto& c = coef_[static_cast<std::size_t>(e)];
      for (int col = 0; col < 4; ++col)
        for (int i = 0; i < 3; ++i) ok[i + 3 * col] += h[i] * c[static_cast<std::size_t>(col)];
    }
  }

  // The residual of term t at x: (value for a plane, 3-vector for a point).
  Eigen::Vector3d term_residual(std::size_t t, const double* x) const {
    const GraphTerm& term = p_.terms[t];
    const Eigen::Vector3d r = carried(term, x) + base_[t];
    if (!term.plane) return r;
    return {r.dot(term.n) - (term.offset ? x[dim_ - 1] : 0.0), 0, 0};
  }
  static std::array<double, 6> rigidity(const double* a) {
    const auto dot = [](const double* u, const double* v) { return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]; };
    return {dot(a, a + 3), dot(a, a + 6),         dot(a + 3, a + 6),
            dot(a, a) - 1, dot(a + 3, a + 3) - 1, dot(a + 6, a + 6) - 1};
  }
  Eigen::Vector3d smoothness(int j, int k, const double* x) const {
    const Eigen::Vector3d d = p_.nodes[static_cast<std::size_t>(k)] - p_.nodes[static_cast<std::size_t>(j)];
    const double* xj = x + 12 * j;
    const double* xk = x + 12 * k;
    Eigen::Vector3d r;
    for (int i = 0; i < 3; ++i)
      r[i] = xj[i] * d[0] + xj[i + 3] * d[1] + xj[i + 6] * d[2] - d[i] + xj[i + 9] - xk[i + 9];
    return r;
  }

  // Huber: rho(s) for s = |r|^2, and rho'(s).
  std::pair<double, double> huber(double s) const {
    const double a = p_.huber;
    if (s <= a * a) return {s, 1.0};
    const double root = std::sqrt(s);
    return {2 * a * root - a * a, a / root};
  }

  double cost(const Eigen::VectorXd& x) const {
    double c = 0;
    for (int j = 0; j < nn_; ++j)
      for (double r : rigidity(x.data() + 12 * j)) c += 0.5 * p_.rigidity_weight * r * r;
    for (const auto& [j, k] : p_.edges)
      c += 0.5 * p_.smoothness_weight * smoothness(j, k, x.data()).squaredNorm();
    for (std::size_t t = 0; t < p_.terms.size(); ++t) {
      const Eigen::Vector3d r = term_residual(t, x.data());
      c += 0.5 * p_.terms[t].weight * huber(p_.terms[t].plane ? r[0] * r[0] : r.squaredNorm()).first;
    }
    return c;
  }

  // The linearisation at x: each term's robust scale sqrt(weight rho'), as Ceres's corrector
  // does for a loss whose second derivative is not positive (Huber's), the gradient J^T f
  // and the 12 x 12 diagonal blocks of J^T J.
  void linearise(const Eigen::VectorXd& x) {
    x_ = x;
    gradient_.setZero(dim_);
    blocks_.assign(static_cast<std::size_t>(nn_), Block::Zero());
    offset_diag_ = 0;
    double* g = gradient_.data();
    for (int j = 0; j < nn_; ++j) {
      const double* a = x.data() + 12 * j;
      const auto r = rigidity(a);
      const auto rows = rigidity_rows(a);
      Block& b = blocks_[static_cast<std::size_t>(j)];
      for (int q = 0; q < 6; ++q) {
        for (int m = 0; m < 9; ++m)
          g[12 * j + m] += p_.rigidity_weight * r[static_cast<std::size_t>(q)] * rows[q][m];
        for (int m = 0; m < 9; ++m)
          for (int l = 0; l < 9; ++l) b(m, l) += p_.rigidity_weight * rows[q][m] * rows[q][l];
      }
    }
    for (const auto& [j, k] : p_.edges) {
      const Eigen::Vector3d r = smoothness(j, k, x.data());
      const Eigen::Vector3d d = p_.nodes[static_cast<std::size_t>(k)] - p_.nodes[static_cast<std::size_t>(j)];
      const std::array<double, 4> c = {d[0], d[1], d[2], 1.0};
      Block& bj = blocks_[static_cast<std::size_t>(j)];
      Block& bk = blocks_[static_cast<std::size_t>(k)];
      for (int i = 0; i < 3; ++i) {
        const double h = p_.smoothness_weight * r[i];
        for (int col = 0; col < 4; ++col) {
          g[12 * j + i + 3 * col] += h * c[static_cast<std::size_t>(col)];
          for (int col2 = 0; col2 < 4; ++col2)
            bj(i + 3 * col, i + 3 * col2) +=
                p_.smoothness_weight * c[static_cast<std::size_t>(col)] * c[static_cast<std::size_t>(col2)];
        }
        g[12 * k + 9 + i] -= h;
        bk(9 + i, 9 + i) += p_.smoothness_weight;
      }
    }
    for (std::size_t t = 0; t < p_.terms.size(); ++t) {
      const GraphTerm& term = p_.terms[t];
      const Eigen::Vector3d r = term_residual(t, x.data());
      const double s2 = term.weight * huber(term.plane ? r[0] * r[0] : r.squaredNorm()).second;
      scale_[t] = s2;  // the squared scale is all the products need
      if (term.plane) {
        scatter(term, s2 * r[0] * term.n, g);
        if (term.offset) {
          g[dim_ - 1] -= s2 * r[0];
          offset_diag_ += s2;
        }
      } else {
        scatter(term, s2 * r, g);
      }
      // Block of node k: s2 (c c^T) (x) (n n^T) for a plane, (c c^T) (x) I for a point.
      Eigen::Matrix3d nn =
          term.plane ? Eigen::Matrix3d(term.n * term.n.transpose()) : Eigen::Matrix3d::Identity();
      nn *= s2;
      for (int e = term.first; e < term.first + term.count; ++e) {
        const auto& c = coef_[static_cast<std::size_t>(e)];
        Block& b = blocks_[static_cast<std::size_t>(p_.influence_node[static_cast<std::size_t>(e)])];
        for (int col = 0; col < 4; ++col)
          for (int col2 = col; col2 < 4; ++col2)
            b.block<3, 3>(3 * col, 3 * col2) +=
                (c[static_cast<std::size_t>(col)] * c[static_cast<std::size_t>(col2)]) * nn;
      }
    }
    for (Block& b : blocks_) {  // the terms filled the upper block triangle only
      for (int col = 0; col < 4; ++col)
        for (int col2 = col + 1; col2 < 4; ++col2)
          b.block<3, 3>(3 * col2, 3 * col) = b.block<3, 3>(3 * col, 3 * col2).transpose();
    }
  }

  // (J^T J) v, added to out (zeroed first).
  void normal_product(const Eigen::VectorXd& v, Eigen::VectorXd* out_vec) const {
    out_vec->setZero(dim_);
    double* out = out_vec->data();
    const double* vp = v.data();
    for (int j = 0; j < nn_; ++j) {
      const double* a = x_.data() + 12 * j;
      const auto rows = rigidity_rows(a);
      const double* vj = vp + 12 * j;
      for (int q = 0; q < 6; ++q) {
        const double u = p_.rigidity_weight * row_product(rows[q], vj);
        for (int m = 0; m < 9; ++m) out[12 * j + m] += u * rows[q][m];
      }
    }
    for (const auto& [j, k] : p_.edges) {
      const Eigen::Vector3d d = p_.nodes[static_cast<std::size_t>(k)] - p_.nodes[static_cast<std::size_t>(j)];
      const double* vj = vp + 12 * j;
      const double* vk = vp + 12 * k;
      for (int i = 0; i < 3; ++i) {
        const double u = p_.smoothness_weight * smoothness_row(d, vj, vk, i);
        out[12 * j + i] += u * d[0];
        out[12 * j + i + 3] += u * d[1];
        out[12 * j + i + 6] += u * d[2];
        out[12 * j + i + 9] += u;
        out[12 * k + i + 9] -= u;
      }
    }
    const double vs = vp[dim_ - 1];
    for (std::size_t t = 0; t < p_.terms.size(); ++t) {
      const GraphTerm& term = p_.terms[t];
      const Eigen::Vector3d z = carried(term, vp);
      const double s2 = scale_[t];
      if (term.plane) {
        const double u = s2 * (z.dot(term.n) - (term.offset ? vs : 0.0));
        scatter(term, u * term.n, out);
        if (term.offset) out[dim_ - 1] -= u;
      } else {
        scatter(term, s2 * z, out);
      }
    }
  }

  // f . (J d) and |J d|^2 for a step d, at the linearisation.
  std::pair<double, double> model_terms(const Eigen::VectorXd& d) const {
    double fj = 0, jj = 0;
    const double* dp = d.data();
    for (int j = 0; j < nn_; ++j) {
      const double* a = x_.data() + 12 * j;
      const auto r = rigidity(a);
      const auto rows = rigidity_rows(a);
      for (int q = 0; q < 6; ++q) {
        const double u = row_product(rows[q], dp + 12 * j);
        fj += p_.rigidity_weight * r[static_cast<std::size_t>(q)] * u;
        jj += p_.rigidity_weight * u * u;
      }
    }
    for (const auto& [j, k] : p_.edges) {
      const Eigen::Vector3d r = smoothness(j, k, x_.data());
      const Eigen::Vector3d d3 =
          p_.nodes[static_cast<std::size_t>(k)] - p_.nodes[static_cast<std::size_t>(j)];
      const double* vj = dp + 12 * j;
      const double* vk = dp + 12 * k;
      for (int i = 0; i < 3; ++i) {
        const double u = smoothness_row(d3, vj, vk, i);
        fj += p_.smoothness_weight * r[i] * u;
        jj += p_.smoothness_weight * u * u;
      }
    }
    for (std::size_t t = 0; t < p_.terms.size(); ++t) {
      const GraphTerm& term = p_.terms[t];
      const Eigen::Vector3d r = term_residual(t, x_.data());
      const Eigen::Vector3d z = carried(term, dp);
      if (term.plane) {
        const double u = z.dot(term.n) - (term.offset ? dp[dim_ - 1] : 0.0);
        fj += scale_[t] * r[0] * u;
        jj += scale_[t] * u * u;
      } else {
        fj += scale_[t] * r.dot(z);
        jj += scale_[t] * z.squaredNorm();
      }
    }
    return {fj, jj};
  }

  const Eigen::VectorXd& gradient() const { return gradient_; }
  const std::vector<Block>& blocks() const { return blocks_; }
  double offset_diag() const { return offset_diag_; }
  bool has_offset() const { return has_offset_; }
  int nodes() const { return nn_; }

 private:
  // A rigidity row (of rigidity_rows) times a node's first 9 entries of v.
  static double row_product(const std::array<double, 9>& row, const double* v) {
    double u = 0;
    for (int m = 0; m < 9; ++m) u += row[m] * v[m];
    return u;
  }
  // Row i of a smoothness residual's Jacobian times v (vj, vk: the edge's two nodes in v).
  static double smoothness_row(const Eigen::Vector3d& d, const double* vj, const double* vk, int i) {
    return vj[i] * d[0] + vj[i + 3] * d[1] + vj[i + 6] * d[2] + vj[i + 9] - vk[i + 9];
  }

  // The rigidity residuals' derivatives with respect to A's 9 entries (rows of 9).
  static std::array<std::array<double, 9>, 6> rigidity_rows(const double* a) {
    std::array<std::array<double, 9>, 6> rows{};
    for (int i = 0; i < 3; ++i) {
      rows[0][i] = a[3 + i];  // c1 . c2
      rows[0][3 + i] = a[i];
      rows[1][i] = a[6 + i];  // c1 . c3
      rows[1][6 + i] = a[i];
      rows[2][3 + i] = a[6 + i];  // c2 . c3
      rows[2][6 + i] = a[3 + i];
      rows[3][i] = 2 * a[i];
      rows[4][3 + i] = 2 * a[3 + i];
      rows[5][6 + i] = 2 * a[6 + i];
    }
    return rows;
  }

  const GraphProblem& p_;
  int nn_;
  Eigen::Index dim_;
  std::vector<std::array<double, 4>> coef_;  // per influence entry: w (y - g_k), w
  std::vector<Eigen::Vector3d> base_;        // per term: sum_k w_k g_k - q
  bool has_offset_ = false;
  Eigen::VectorXd x_, gradient_;
  std::vector<double> scale_;  // per term: weight rho' at the linearisation
  std::vector<Block> blocks_;
  double offset_diag_ = 0;
};

Eigen::VectorXd pack(const NodeParameters& params, double offset) {
  Eigen::VectorXd x(12 * static_cast<Eigen::Index>(params.size()) + 1);
  for (std::size_t k = 0; k < params.size(); ++k)
    for (int m = 0; m < 12; ++m)
      x[12 * static_cast<Eigen::Index>(k) + m] = params[k][static_cast<std::size_t>(m)];
  x[x.size() - 1] = offset;
  return x;
}

void check(const GraphProblem& p, const NodeParameters& params) {
  if (params.size() != p.nodes.size())
    throw InvalidInputError("deformation solve: one parameter block per node needed");
  if (p.influence_node.size() != p.influence_weight.size())
    throw InvalidInputError("deformation solve: one weight per influence needed");
  for (const GraphTerm& t : p.terms)
    if (t.first < 0 || t.count < 0 || static_cast<std::size_t>(t.first + t.count) > p.influence_node.size())
      throw InvalidInputError("deformation solve: a term's influences lie outside the list");
  if (!(p.huber > 0) || !(p.offset_bound >= 0))
    throw InvalidInputError("deformation solve: bad Huber threshold or offset bound");
}

}  // namespace

double graph_cost(const GraphProblem& p, const NodeParameters& params, double offset) {
  check(p, params);
  return Solver(p).cost(pack(params, offset));
}

Eigen::VectorXd graph_gradient(const GraphProblem& p, const NodeParameters& params, double offset) {
  check(p, params);
  Solver s(p);
  s.linearise(pack(params, offset));
  return s.gradient();
}

GraphSolveSummary solve_graph(const GraphProblem& p, const GraphSolveOptions& o, NodeParameters* params,
                              double* offset) {
  check(p, *params);
  GraphSolveSummary summary;
  Solver s(p);
  const int nn = s.nodes();
  const Eigen::Index dim = s.dim();
  Eigen::VectorXd x = pack(*params, *offset);
  const double bound = p.offset_bound;
  const auto project = [&](Eigen::VectorXd* v) {
    (*v)[dim - 1] = s.has_offset() ? std::clamp((*v)[dim - 1], -bound, bound) : (*v)[dim - 1];
  };
  project(&x);
  double cost = s.cost(x);
  summary.initial_cost = cost;
  s.linearise(x);
  // Ceres's defaults for its Levenberg-Marquardt: the radius, its updates, the Marquardt
  // diagonal's clamp, the smallest relative decrease of a step taken.
  double radius = 1e4, decrease = 2;
  constexpr double kMinDiagonal = 1e-6, kMaxDiagonal = 1e32, kMaxRadius = 1e16, kMinRadius = 1e-32;
  constexpr double kMinRelativeDecrease = 1e-3, kGradientTolerance = 1e-10, kParameterTolerance = 1e-8;
  Eigen::VectorXd diag(dim), step(dim), r(dim), z(dim), dir(dim), q(dim), candidate(dim);
  std::vector<Eigen::LLT<Block>> precond(static_cast<std::size_t>(nn));
  while (summary.iterations < o.max_iterations) {
    // The projected gradient's largest entry.
    Eigen::VectorXd moved = x - s.gradient();
    project(&moved);
    if ((x - moved).lpNorm<Eigen::Infinity>() <= kGradientTolerance) break;
    ++summary.iterations;
    // An offset at its bound that the gradient pushes outward stays there for this step (an
    // active set): a step projected back onto the bound would leave the model mismatched and
    // the trust region shrinking, as Ceres's bounded steps did.
    const double xs = x[dim - 1], gs = s.gradient()[dim - 1];
    const bool free_offset = s.has_offset() && !((xs >= bound && gs < 0) || (xs <= -bound && gs > 0));
    // The damped normal equations (J^T J + D / radius) step = -J^T f, D = diag(J^T J) clamped.
    for (int k = 0; k < nn; ++k)
      for (int m = 0; m < 12; ++m)
        diag[12 * k + m] =
            std::clamp(s.blocks()[static_cast<std::size_t>(k)](m, m), kMinDiagonal, kMaxDiagonal);
    diag[dim - 1] = free_offset ? std::clamp(s.offset_diag(), kMinDiagonal, kMaxDiagonal) : 1.0;
    const Eigen::VectorXd damping = diag / radius;
    for (int k = 0; k < nn; ++k) {
      Block b = s.blocks()[static_cast<std::size_t>(k)];
      for (int m = 0; m < 12; ++m) b(m, m) += damping[12 * k + m];
      precond[static_cast<std::size_t>(k)].compute(b);
    }
    const double offset_precond = free_offset ? s.offset_diag() + damping[dim - 1] : 1.0;
    const auto apply_precond = [&](const Eigen::VectorXd& in, Eigen::VectorXd* out) {
      for (int k = 0; k < nn; ++k)
        out->segment<12>(12 * k) = precond[static_cast<std::size_t>(k)].solve(in.segment<12>(12 * k));
      (*out)[dim - 1] = free_offset ? in[dim - 1] / offset_precond : 0.0;
    };
    // Preconditioned conjugate gradients from 0, stopped as Ceres stops them inside a
    // trust-region step: when iteration i gains less than eta / i of the quadratic model.
    const Eigen::VectorXd b = -s.gradient();
    step.setZero();
    r = b;
    if (!free_offset) r[dim - 1] = 0;
    apply_precond(r, &z);
    dir = z;
    double rz = r.dot(z), q_prev = 0;
    const double b_norm = r.norm();
    for (int it = 1; it <= o.max_linear_iterations && b_norm > 0; ++it) {
      ++summary.linear_iterations;
      s.normal_product(dir, &q);
      q += damping.cwiseProduct(dir);
      if (!free_offset) q[dim - 1] = 0;
      const double pq = dir.dot(q);
      if (!(pq > 0) || !std::isfinite(pq)) break;
      const double alpha = rz / pq;
      step += alpha * dir;
      r -= alpha * q;
      const double q_now = -0.5 * step.dot(b + r);
      if (q_now < 0 && it * (q_now - q_prev) / q_now < o.eta) break;
      q_prev = q_now;
      if (r.norm() <= 1e-14 * b_norm) break;
      apply_precond(r, &z);
      const double rz_new = r.dot(z);
      dir = z + (rz_new / rz) * dir;
      rz = rz_new;
    }
    candidate = x + step;
    project(&candidate);
    const Eigen::VectorXd taken = candidate - x;
    if (taken.norm() <= kParameterTolerance * (x.norm() + kParameterTolerance)) break;
    const auto [fj, jj] = s.model_terms(taken);
    const double model = -(fj + 0.5 * jj);
    const double new_cost = s.cost(candidate);
    if (std::isfinite(new_cost) && std::abs(cost - new_cost) <= o.function_tolerance * std::abs(cost)) break;
    const double ratio = (cost - new_cost) / model;
    if (std::isfinite(new_cost) && model > 0 && ratio > kMinRelativeDecrease) {
      x = candidate;
      cost = new_cost;
      radius = std::min(kMaxRadius, radius / std::max(1.0 / 3.0, 1.0 - std::pow(2 * ratio - 1, 3)));
      decrease = 2;
      s.linearise(x);
    } else {
      radius /= decrease;
      decrease *= 2;
      if (radius < kMinRadius) break;
    }
  }
  summary.final_cost = cost;
  for (int k = 0; k < nn; ++k)
    for (int m = 0; m < 12; ++m)
      (*params)[static_cast<std::size_t>(k)][static_cast<std::size_t>(m)] = x[12 * k + m];
  *offset = x[dim - 1];
  return summary;
}

}  // namespace brainmatch::matching::detail
