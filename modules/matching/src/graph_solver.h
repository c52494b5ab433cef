#pragma once
// The deformation graph's least-squares fit (internal to the matching module; its own header
// so the tests can compare it with a Ceres solve of the same problem).
//
// Why not Ceres: the problem has one structure, known in advance. Every node is one block of
// 12 parameters (A_k column-major, then t_k); every carried point depends linearly on its few
// nodes; only the rigidity terms are nonlinear. Ceres's CGNR spent its time walking 1 x 12
// Jacobian cells of a generic block-sparse matrix: OASIS-02 onto oasis-01, 687 nodes and
// 35-37 k pairs, 0.41-0.49 s per solve (linear solver 0.27-0.32 s, Jacobian 0.10-0.12 s).
// Here the products with J and J^T are computed from the terms themselves (a carried point's
// row for node k is its normal times (w_k (y - g_k), w_k)), with nothing stored per cell.
//
// The method is Ceres's Levenberg-Marquardt as configured before (the same cost, the same
// trust-region updates, the Marquardt diagonal, a block-Jacobi preconditioned conjugate
// gradient on the normal equations stopped by the same relative-decrease test, the robust
// loss folded into the residuals as Ceres does for a loss without curvature), so it reaches
// the same minimum; the steps differ in rounding only.
#include <Eigen/Core>
#include <array>
#include <utility>
#include <vector>

namespace brainmatch::matching::detail {

//! A point y carried by its nodes, x = sum_k w_k (A_k (y - g_k) + g_k + t_k), against a
//! target q: point-to-plane, r = (x - q) . n - s (s: the shared offset, when `offset`), or
//! point-to-point, r = x - q. Its cost is weight * huber(|r|^2) / 2.
struct GraphTerm {
  int first = 0;  //!< its nodes: GraphProblem::influence_node[first, first + count)
  int count = 0;
  Eigen::Vector3d y = Eigen::Vector3d::Zero();
  Eigen::Vector3d q = Eigen::Vector3d::Zero();
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  bool plane = true;
  bool offset = false;
  double weight = 1;
};

//! Cost = rigidity_weight / 2 * sum_k |(c1.c2, c1.c3, c2.c3, c1.c1 - 1, c2.c2 - 1, c3.c3 - 1)|^2
//! (c: the columns of A_k) + smoothness_weight / 2 * sum_(j,k) |A_j (g_k - g_j) + g_j + t_j -
//! (g_k + t_k)|^2 + the terms' costs.
struct GraphProblem {
  std::vector<Eigen::Vector3d> nodes;
  std::vector<std::pair<int, int>> edges;
  double rigidity_weight = 1;
  double smoothness_weight = 1;
  std::vector<GraphTerm> terms;
  std::vector<int> influence_node;
  std::vector<double> influence_weight;
  double huber = 1.5;         //!< Huber's threshold on |r| (mm)
  double offset_bound = 1.0;  //!< |s| <= this
};

struct GraphSolveOptions {
  int max_iterations = 15;           //!< trust-region steps, taken or not
  double function_tolerance = 1e-4;  //!< stop when a step changes the cost by less than this share
  int max_linear_iterations = 100;
  double eta = 0.1;  //!< the conjugate gradient stops when an iteration gains less than this share
};

struct GraphSolveSummary {
  int iterations = 0;  //!< steps tried
  int linear_iterations = 0;
  double initial_cost = 0;
  double final_cost = 0;
};

using NodeParameters = std::vector<std::array<double, 12>>;

//! The cost at (params, offset).
double graph_cost(const GraphProblem& p, const NodeParameters& params, double offset);
//! The cost's gradient at (params, offset): 12 per node, then the offset's.
Eigen::VectorXd graph_gradient(const GraphProblem& p, const NodeParameters& params, double offset);
//! Minimises the cost from (params, offset), in place. Single-threaded; the same bytes for
//! the same problem.
GraphSolveSummary solve_graph(const GraphProblem& p, const GraphSolveOptions& o, NodeParameters* params,
                              double* offset);

}  // namespace brainmatch::matching::detail
