// The deformation graph's own least-squares solver (src/graph_solver.h): its gradient against
// finite differences of its cost, and its minimum against Ceres's on the same problem
// (written here with Ceres's automatic differentiation and Huber loss, as the deformation
// was solved before), with and without the offset's bound at work.
#include "../src/graph_solver.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

#include "brainmatch/core/error.h"

namespace brainmatch::matching {
namespace {

using detail::GraphProblem;
using detail::GraphTerm;
using detail::NodeParameters;

// Nodes on a 12 mm grid over a slab, each point carried by its 4 nearest nodes (weights as
// the deformation's), targets from a known smooth map plus noise, a few of them outliers
// (beyond Huber's threshold); planes with the shared offset, and some points.
GraphProblem make_problem(double planted_offset, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.2);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  GraphProblem p;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 2; ++k) p.nodes.emplace_back(12.0 * i, 12.0 * j, 12.0 * k);
  const int nn = static_cast<int>(p.nodes.size());
  for (int a = 0; a < nn; ++a)
    for (int b = 0; b < nn; ++b)
      if (a != b && (p.nodes[a] - p.nodes[b]).norm() < 12.5) p.edges.emplace_back(a, b);
  p.rigidity_weight = 1.0;
  p.smoothness_weight = 3.0;
  p.huber = 1.5;
  p.offset_bound = 1.0;
  const auto planted = [](const Eigen::Vector3d& x) {  // a smooth map of a few mm
    return Eigen::Vector3d(x.x() + 2.0 * std::sin(x.y() / 15.0), x.y() + 1.5 * std::cos(x.x() / 20.0),
                           x.z() + 0.04 * x.x());
  };
  for (int s = 0; s < 400; ++s) {
    const Eigen::Vector3d y(36 * u(rng), 24 * u(rng), 12 * u(rng));
    std::vector<std::pair<double, int>> by_distance;
    for (int k = 0; k < nn; ++k) by_distance.emplace_back((p.nodes[k] - y).norm(), k);
    std::sort(by_distance.begin(), by_distance.end());
    GraphTerm t;
    t.first = static_cast<int>(p.influence_node.size());
    t.count = 4;
    double sum = 0;
    std::vector<double> w;
    for (int i = 0; i < 4; ++i) {
      const double a = 1.0 - by_distance[i].first / (by_distance[4].first + 1e-9);
      w.push_back(a * a + 1e-12);
      sum += w.back();
    }
    for (int i = 0; i < 4; ++i) {
      p.influence_node.push_back(by_distance[i].second);
      p.influence_weight.push_back(w[i] / sum);
    }
    t.y = y;
    const bool outlier = s % 37 == 0;
    t.n = Eigen::Vector3d(noise(rng), noise(rng), 1.0).normalized();
    t.plane = s % 5 != 0;
    t.offset = t.plane;
    // A plane's target lies planted_offset behind the carried point along n (so the fit
    // should find that offset), a point's on it.
    t.q = planted(y) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)) -
          (t.plane ? planted_offset : 0.0) * t.n +
          (outlier ? Eigen::Vector3d(6, -5, 4) : Eigen::Vector3d::Zero());
    t.weight = t.plane ? 0.2 : 0.5;
    p.terms.push_back(t);
  }
  return p;
}

NodeParameters identity(int nn) {
  return NodeParameters(static_cast<std::size_t>(nn), {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0});
}

// A non-trivial state: sheared affines and translations.
NodeParameters sheared(int nn) {
  NodeParameters x = identity(nn);
  for (int k = 0; k < nn; ++k)
    for (int m = 0; m < 12; ++m) x[k][m] += 0.05 * std::sin(1.7 * k + 0.9 * m) * (m < 9 ? 1.0 : 20.0);
  return x;
}

// The same problem for Ceres.
struct Rigidity {
  template <typename T>
  bool operator()(const T* const a, T* r) const {
    auto dot = [](const T* x, const T* y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
    r[0] = dot(a, a + 3);
    r[1] = dot(a, a + 6);
    r[2] = dot(a + 3, a + 6);
    r[3] = dot(a, a) - T(1);
    r[4] = dot(a + 3, a + 3) - T(1);
    r[5] = dot(a + 6, a + 6) - T(1);
    return true;
  }
};
struct Smoothness {
  Eigen::Vector3d gj, gk;
  template <typename T>
  bool operator()(const T* const pj, const T* const pk, T* r) const {
    const Eigen::Vector3d d = gk - gj;
    for (int i = 0; i < 3; ++i)
      r[i] = pj[i] * T(d[0]) + pj[3 + i] * T(d[1]) + pj[6 + i] * T(d[2]) + T(gj[i]) + pj[9 + i] - T(gk[i]) -
             pk[9 + i];
    return true;
  }
};
struct Carried {
  const GraphProblem* p;
  GraphTerm t;
  template <typename T>
  bool operator()(const T* const* blocks, T* r) const {
    T x[3] = {T(0), T(0), T(0)};
    for (int e = 0; e < t.count; ++e) {
      const T* b = blocks[e];
      const int k = p->influence_node[t.first + e];
      const double w = p->influence_weight[t.first + e];
      const Eigen::Vector3d d = t.y - p->nodes[k];
      for (int i = 0; i < 3; ++i)
        x[i] += w * (b[i] * d[0] + b[3 + i] * d[1] + b[6 + i] * d[2] + p->nodes[k][i] + b[9 + i]);
    }
    if (t.plane) {
      r[0] = (x[0] - t.q[0]) * t.n[0] + (x[1] - t.q[1]) * t.n[1] + (x[2] - t.q[2]) * t.n[2];
      if (t.offset) r[0] -= blocks[t.count][0];
    } else {
      for (int i = 0; i < 3; ++i) r[i] = x[i] - t.q[i];
    }
    return true;
  }
};

// With `fix_offset`, the offset stays where it is (a constant block).
double ceres_solve(const GraphProblem& p, NodeParameters* x, double* offset, bool fix_offset = false) {
  ceres::Problem problem;
  const int nn = static_cast<int>(p.nodes.size());
  for (int j = 0; j < nn; ++j)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Rigidity, 6, 12>(new Rigidity),
                             new ceres::ScaledLoss(nullptr, p.rigidity_weight, ceres::TAKE_OWNERSHIP),
                             (*x)[j].data());
  for (const auto& [j, k] : p.edges)
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<Smoothness, 3, 12, 12>(new Smoothness{p.nodes[j], p.nodes[k]}),
        new ceres::ScaledLoss(nullptr, p.smoothness_weight, ceres::TAKE_OWNERSHIP), (*x)[j].data(),
        (*x)[k].data());
  bool any_offset = false;
  for (const GraphTerm& t : p.terms) {
    auto* cost = new ceres::DynamicAutoDiffCostFunction<Carried>(new Carried{&p, t});
    std::vector<double*> blocks;
    for (int e = 0; e < t.count; ++e) {
      cost->AddParameterBlock(12);
      blocks.push_back((*x)[p.influence_node[t.first + e]].data());
    }
    if (t.plane && t.offset) {
      cost->AddParameterBlock(1);
      blocks.push_back(offset);
      any_offset = true;
    }
    cost->SetNumResiduals(t.plane ? 1 : 3);
    problem.AddResidualBlock(
        cost, new ceres::ScaledLoss(new ceres::HuberLoss(p.huber), t.weight, ceres::TAKE_OWNERSHIP), blocks);
  }
  if (any_offset && fix_offset) {
    problem.SetParameterBlockConstant(offset);
  } else if (any_offset) {
    problem.SetParameterLowerBound(offset, 0, -p.offset_bound);
    problem.SetParameterUpperBound(offset, 0, p.offset_bound);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 200;
  so.function_tolerance = 1e-15;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  EXPECT_TRUE(summary.IsSolutionUsable()) << summary.BriefReport();
  return summary.final_cost;
}

TEST(GraphSolver, GradientMatchesFiniteDifferencesOfTheCost) {
  const GraphProblem p = make_problem(0.4, 3);
  const int nn = static_cast<int>(p.nodes.size());
  const NodeParameters x = sheared(nn);
  const double offset = 0.3;
  const Eigen::VectorXd g = detail::graph_gradient(p, x, offset);
  ASSERT_EQ(g.size(), 12 * nn + 1);
  // Some terms lie beyond Huber's threshold at this state, so both branches are checked.
  int beyond = 0;
  for (std::size_t t = 0; t < p.terms.size(); ++t) {
    GraphProblem one = p;
    one.terms = {p.terms[t]};
    one.rigidity_weight = 0;
    one.smoothness_weight = 0;
    if (detail::graph_cost(one, x, offset) < 0.5 * p.terms[t].weight * (p.huber * p.huber)) continue;
    ++beyond;
  }
  EXPECT_GT(beyond, 5);
  double worst = 0;
  const double h = 1e-6;
  for (int i = 0; i < g.size(); ++i) {
    NodeParameters up = x, down = x;
    double off_up = offset, off_down = offset;
    if (i < 12 * nn) {
      up[i / 12][i % 12] += h;
      down[i / 12][i % 12] -= h;
    } else {
      off_up += h;
      off_down -= h;
    }
    const double numeric =
        (detail::graph_cost(p, up, off_up) - detail::graph_cost(p, down, off_down)) / (2 * h);
    worst = std::max(worst, std::abs(numeric - g[i]) / std::max(1.0, std::abs(g[i])));
  }
  EXPECT_LT(worst, 1e-5);
  EXPECT_GT(g.cwiseAbs().maxCoeff(), 1.0);  // a gradient of zeros would match nothing
}

// The solver's minimum is Ceres's: the same cost to 1e-9 and the same parameters to 1e-5, run
// to convergence from the same sheared start; first with the offset inside its bound, then
// planted beyond it. There the solver must stop at the bound, and Ceres is given the offset
// fixed at the bound: its bounded Levenberg-Marquardt (a projected step) stalls there at a
// higher cost (66.6 against 56.6 on this problem).
void expect_ceres_minimum(double planted_offset, double expected_offset, bool at_bound) {
  const GraphProblem p = make_problem(planted_offset, 7);
  const int nn = static_cast<int>(p.nodes.size());
  NodeParameters ours = sheared(nn), theirs = sheared(nn);
  double our_offset = 0, their_offset = at_bound ? expected_offset : 0.0;
  detail::GraphSolveOptions o;
  o.max_iterations = 200;
  o.function_tolerance = 1e-15;
  o.max_linear_iterations = 500;
  o.eta = 1e-6;
  const auto summary = detail::solve_graph(p, o, &ours, &our_offset);
  const double their_cost = ceres_solve(p, &theirs, &their_offset, at_bound);
  EXPECT_LT(summary.final_cost, summary.initial_cost);
  EXPECT_NEAR(summary.final_cost, detail::graph_cost(p, ours, our_offset), 1e-9 * summary.final_cost);
  EXPECT_NEAR(summary.final_cost, their_cost, 1e-9 * their_cost);
  double worst = 0;
  for (int k = 0; k < nn; ++k)
    for (int m = 0; m < 12; ++m) worst = std::max(worst, std::abs(ours[k][m] - theirs[k][m]));
  EXPECT_LT(worst, 1e-5);
  EXPECT_NEAR(our_offset, their_offset, 1e-6);
  EXPECT_NEAR(our_offset, expected_offset, at_bound ? 0.0 : 0.15);
}

TEST(GraphSolver, ReachesCeressMinimum) { expect_ceres_minimum(0.4, 0.4, false); }

TEST(GraphSolver, ReachesCeressMinimumWithTheOffsetAtItsBound) { expect_ceres_minimum(2.5, 1.0, true); }

TEST(GraphSolver, RefusesTermsOutsideTheProblem) {
  GraphProblem p = make_problem(0.0, 1);
  NodeParameters x = identity(static_cast<int>(p.nodes.size()));
  double offset = 0;
  NodeParameters short_x(3);
  EXPECT_THROW(detail::solve_graph(p, {}, &short_x, &offset), InvalidInputError);
  p.influence_node[0] = 1000;
  EXPECT_THROW(detail::solve_graph(p, {}, &x, &offset), InvalidInputError);
  p = make_problem(0.0, 1);
  p.terms[0].count = 1 << 20;
  EXPECT_THROW(detail::solve_graph(p, {}, &x, &offset), InvalidInputError);
}

}  // namespace
}  // namespace brainmatch::matching
