// The deformation's carried-point residual: its analytic Jacobian against Ceres's numeric
// differentiation (ceres::GradientChecker), point-to-point and point-to-plane, at a
// non-trivial state (sheared, rotated affines; translations; unequal weights).
#include "../src/carried_cost.h"

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <array>
#include <vector>

namespace brainmatch::matching {
namespace {

struct State {
  std::vector<std::array<double, 9>> a;
  std::vector<std::array<double, 3>> t;
  std::vector<std::array<double, 12>> node;  // A column-major, then t: one block per node
  std::vector<const double*> blocks() {
    node.resize(a.size());
    std::vector<const double*> p;
    for (std::size_t k = 0; k < a.size(); ++k) {
      std::copy(a[k].begin(), a[k].end(), node[k].begin());
      std::copy(t[k].begin(), t[k].end(), node[k].begin() + 9);
      p.push_back(node[k].data());
    }
    return p;
  }
};

State three_nodes() {
  State s;
  s.a = {{1.1, 0.2, -0.1, -0.3, 0.9, 0.05, 0.2, 0.1, 1.2},
         {0.8, -0.1, 0.3, 0.4, 1.05, -0.2, 0.0, 0.3, 0.95},
         {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}};
  s.t = {{0.5, -1.0, 2.0}, {-0.3, 0.7, 0.1}, {1.5, 0.0, -2.5}};
  return s;
}

void expect_jacobian_matches(bool plane, bool offset = false) {
  const Eigen::Vector3d y(3.0, -2.0, 5.0);
  const std::vector<Eigen::Vector3d> g = {{0, 0, 0}, {10, -4, 2}, {-6, 8, 1}};
  const std::vector<double> w = {0.5, 0.3, 0.2};
  const Eigen::Vector3d q(4.0, 1.0, -3.0);
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  const detail::CarriedCost cost(y, g, w, q, n, plane, offset);
  ASSERT_EQ(cost.num_residuals(), plane ? 1 : 3);
  ASSERT_EQ(cost.parameter_block_sizes().size(), offset ? 4u : 3u);
  ceres::NumericDiffOptions numeric;
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  const ceres::GradientChecker checker(&cost, no_manifolds, numeric);
  ceres::GradientChecker::ProbeResults results;
  State s = three_nodes();
  auto blocks = s.blocks();
  const double shift = 0.7;  // the offset along the normal
  if (offset) blocks.push_back(&shift);
  EXPECT_TRUE(checker.Probe(blocks.data(), 1e-7, &results)) << results.error_log;
  EXPECT_LT(results.maximum_relative_error, 1e-7);
  // The analytic Jacobian is not all zeros (a check that compared nothing would pass too).
  double largest = 0;
  for (const auto& j : results.jacobians) largest = std::max(largest, j.cwiseAbs().maxCoeff());
  EXPECT_GT(largest, 0.1);
}

TEST(CarriedCost, PointToPointJacobianMatchesNumericDifferentiation) { expect_jacobian_matches(false); }

TEST(CarriedCost, PointToPlaneWithOffsetJacobianMatchesNumericDifferentiation) { expect_jacobian_matches(true, true); }

TEST(CarriedCost, PointToPlaneJacobianMatchesNumericDifferentiation) { expect_jacobian_matches(true); }

}  // namespace
}  // namespace brainmatch::matching
