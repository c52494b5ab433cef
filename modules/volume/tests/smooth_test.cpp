// Presmoothing: the paper's 3x3x3 discrete Gaussian and ITK's Gaussian with sigma in mm.
#include "brainmatch/volume/smooth.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "brainmatch/core/error.h"
#include "volume_test_util.h"

namespace brainmatch::volume {
namespace {

using test::make_volume;

// The 1-D kernel [w1, w0, w1]: exp(-x^2/2) at x = -1, 0, 1, normalised.
const double kW1 = std::exp(-0.5) / (1.0 + 2.0 * std::exp(-0.5));
const double kW0 = 1.0 - 2.0 * kW1;

Eigen::Matrix4d spacing_affine(double sx, double sy, double sz) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 0) = sx;
  m(1, 1) = sy;
  m(2, 2) = sz;
  m.topRightCorner<3, 1>() << -10, 5, 2;
  return m;
}

double sum(const Volume& v) { return std::accumulate(v.voxels.begin(), v.voxels.end(), 0.0); }

TEST(Smooth, KernelWeightsAreTheSampledUnitGaussian) {
  EXPECT_NEAR(kW1, 0.274068619, 1e-9);
  EXPECT_NEAR(kW0, 0.451862762, 1e-9);
  EXPECT_NEAR(kW1 / kW0, std::exp(-0.5), 1e-12);
}

TEST(Smooth, ConstantRegionStaysConstant) {
  // The whole of a constant image stays constant (borders repeat their value).
  const Volume flat = make_volume({7, 6, 5}, spacing_affine(1, 1, 1), [](int, int, int) { return 42.0f; });
  for (float x : smooth(flat).voxels) ASSERT_NEAR(x, 42.0f, 1e-4f);

  // Inside a constant block, voxels more than one voxel from its edge keep their value.
  const Volume block = make_volume({16, 16, 16}, spacing_affine(1, 1, 1), [](int i, int j, int k) {
    return (i >= 3 && i < 13 && j >= 3 && j < 13 && k >= 3 && k < 13) ? 80.0f : 0.0f;
  });
  const Volume s = smooth(block);
  for (int k = 4; k < 12; ++k)
    for (int j = 4; j < 12; ++j)
      for (int i = 4; i < 12; ++i) ASSERT_NEAR(s.at(i, j, k), 80.0f, 1e-4f) << i << "," << j << "," << k;
  // Two voxels outside the block nothing arrives.
  EXPECT_EQ(s.at(1, 8, 8), 0.0f);
  EXPECT_EQ(s.at(8, 14, 8), 0.0f);
}

TEST(Smooth, SingleBrightVoxelSpreadsIntoSeparableKernel) {
  const Volume delta = make_volume({9, 9, 9}, spacing_affine(0.5, 1, 3), [](int i, int j, int k) {
    return i == 4 && j == 4 && k == 4 ? 1000.0f : 0.0f;
  });
  const Volume s = smooth(delta);  // the default kernel works in voxels, whatever the spacing
  auto w = [](int d) { return d == 0 ? kW0 : kW1; };
  for (int dk = -1; dk <= 1; ++dk)
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        const double expected = 1000.0 * w(di) * w(dj) * w(dk);
        EXPECT_NEAR(s.at(4 + di, 4 + dj, 4 + dk), expected, 1e-3) << di << "," << dj << "," << dk;
      }
  EXPECT_NEAR(s.at(4, 4, 4), 1000.0 * kW0 * kW0 * kW0, 1e-3);  // 92.26
  EXPECT_NEAR(s.at(5, 4, 4), 1000.0 * kW1 * kW0 * kW0, 1e-3);  // 55.96
  EXPECT_NEAR(s.at(3, 5, 4), 1000.0 * kW1 * kW1 * kW0, 1e-3);  // 33.94
  EXPECT_NEAR(s.at(5, 3, 5), 1000.0 * kW1 * kW1 * kW1, 1e-3);  // 20.59
  EXPECT_EQ(s.at(6, 4, 4), 0.0f);
  EXPECT_EQ(s.at(4, 2, 4), 0.0f);
  EXPECT_EQ(s.at(4, 4, 6), 0.0f);
  EXPECT_NEAR(sum(s), 1000.0, 1e-3);
  EXPECT_EQ(s.geometry.size, delta.geometry.size);
  EXPECT_EQ(s.geometry.voxel_to_ras, delta.geometry.voxel_to_ras);
}

TEST(Smooth, SumPreservedAwayFromBorders) {
  // Deterministic structure, zero within two voxels of every face.
  const Volume v = make_volume({20, 18, 16}, spacing_affine(1, 1, 1), [](int i, int j, int k) {
    if (i < 2 || j < 2 || k < 2 || i >= 18 || j >= 16 || k >= 14) return 0.0f;
    return static_cast<float>((i * 7 + j * 13 + k * 29) % 17) * 5.0f;
  });
  const Volume s = smooth(v);
  EXPECT_NEAR(sum(s), sum(v), 1e-6 * sum(v));
  EXPECT_GT(sum(v), 1000.0);
}

TEST(Smooth, DisabledReturnsTheInput) {
  const Volume v = make_volume({5, 5, 5}, spacing_affine(1, 2, 3), test::index_value);
  SmoothOptions o;
  o.enabled = false;
  const Volume s = smooth(v, o);
  EXPECT_EQ(s.voxels, v.voxels);
  EXPECT_EQ(s.geometry.voxel_to_ras, v.geometry.voxel_to_ras);
}

TEST(Smooth, NegativeOrNanSigmaIsRefused) {
  const Volume v = make_volume({5, 5, 5}, spacing_affine(1, 1, 1), test::index_value);
  SmoothOptions o;
  o.sigma_mm = -1;
  EXPECT_THROW(smooth(v, o), InvalidInputError);
  o.sigma_mm = std::nan("");
  EXPECT_THROW(smooth(v, o), InvalidInputError);
}

TEST(Smooth, SigmaInMmGivesThatVarianceOnAnisotropicGrid) {
  // Spacing 0.5, 1 and 2 mm; sigma 2 mm is 4, 2 and 1 voxels.
  const std::array<double, 3> spacing{0.5, 1.0, 2.0};
  const std::array<int, 3> size{81, 41, 21};
  const std::array<int, 3> centre{40, 20, 10};
  const Volume delta = make_volume(
      size, spacing_affine(spacing[0], spacing[1], spacing[2]),
      [&](int i, int j, int k) { return i == centre[0] && j == centre[1] && k == centre[2] ? 1.0f : 0.0f; });
  SmoothOptions o;
  o.sigma_mm = 2.0;
  const Volume s = smooth(delta, o);
  EXPECT_EQ(s.geometry.voxel_to_ras, delta.geometry.voxel_to_ras);
  // Variance of the spread along each axis, in mm^2.
  std::array<double, 3> moment{0, 0, 0};
  double total = 0;
  for (int k = 0; k < size[2]; ++k)
    for (int j = 0; j < size[1]; ++j)
      for (int i = 0; i < size[0]; ++i) {
        const double x = s.at(i, j, k);
        const int ijk[3] = {i, j, k};
        total += x;
        for (int a = 0; a < 3; ++a) {
          const double d = (ijk[a] - centre[a]) * spacing[a];
          moment[a] += x * d * d;
        }
      }
  EXPECT_NEAR(total, 1.0, 0.02);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(moment[a] / total, 4.0, 0.4) << "axis " << a;
  }
  // The spread is symmetric about the delta.
  EXPECT_NEAR(s.at(centre[0] - 3, centre[1], centre[2]), s.at(centre[0] + 3, centre[1], centre[2]), 1e-7);
}

}  // namespace
}  // namespace brainmatch::volume
