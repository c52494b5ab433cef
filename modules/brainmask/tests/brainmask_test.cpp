// Brain masks with known answers: balls, phantoms with and without a head.
#include <gtest/gtest.h>

#include <cmath>

#include "../src/morphology.h"
#include "brainmatch/brainmask/brainmask.h"

namespace brainmatch::brainmask {
namespace {

TEST(Morphology, DistanceInsideABallIsItsDepth) {
  detail::Grid g;
  g.size = {41, 35, 31};
  g.spacing = Eigen::Vector3d(0.8, 1.0, 1.3);
  detail::Bits ball(g.count());
  const Eigen::Vector3d c(16.0, 17.0, 19.5);
  const double r = 12.0;
  auto pos = [&](int i, int j, int k) { return Eigen::Vector3d(i * 0.8, j * 1.0, k * 1.3); };
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i)
        ball[i + g.size[0] * (j + g.size[1] * k)] = (pos(i, j, k) - c).norm() < r;
  const auto d2 = detail::squared_distance(ball, g, 0, 2);
  double worst = 0;
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i) {
        const std::size_t q = i + g.size[0] * (j + g.size[1] * k);
        if (!ball[q]) {
          EXPECT_EQ(d2[q], 0.0f);
          continue;
        }
        const double depth = r - (pos(i, j, k) - c).norm();
        worst = std::max(worst, std::abs(std::sqrt(d2[q]) - depth));
      }
  EXPECT_LT(worst, 1.4);  // within about one voxel of the discretised boundary
  const auto eroded = detail::erode(ball, g, 4.0, 1);
  const auto filled = detail::fill_holes(eroded, g);
  EXPECT_EQ(eroded, filled);
}

}  // namespace
}  // namespace brainmatch::brainmask
