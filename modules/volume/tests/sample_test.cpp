// Known answers for the intensity samples: trilinear interpolation is exact on a linear
// function, on any grid.
#include "brainmatch/volume/sample.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "brainmatch/core/error.h"
#include "brainmatch/volume/resample.h"

using namespace brainmatch;

namespace {

volume::Volume oblique_grid(int n) {
  volume::Volume v;
  v.geometry.size = {n, n + 2, n - 1};
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  v.geometry.voxel_to_ras.topLeftCorner<3, 3>() = rot * Eigen::Vector3d(1.2, 0.9, 1.5).asDiagonal();
  v.geometry.voxel_to_ras.topRightCorner<3, 1>() = Eigen::Vector3d(-10, 4, 7);
  v.voxels.assign(v.geometry.voxel_count(), 0.0f);
  return v;
}

const Eigen::Vector3d kSlope(2.0, -1.0, 3.0);
double ramp(const Eigen::Vector3d& x) { return 500.0 + kSlope.dot(x); }

}  // namespace

TEST(GradientSampler, IsExactOnALinearFunctionOnAnObliqueAnisotropicGrid) {
  volume::Volume v = oblique_grid(20);
  for (int k = 0; k < v.geometry.size[2]; ++k)
    for (int j = 0; j < v.geometry.size[1]; ++j)
      for (int i = 0; i < v.geometry.size[0]; ++i)
        v.at(i, j, k) = static_cast<float>(ramp(v.geometry.to_world(Eigen::Vector3d(i, j, k))));
  const volume::GradientSampler s(v);
  int inside = 0;
  for (double a = 2.0; a < 17.0; a += 1.37) {
    const Eigen::Vector3d x = v.geometry.to_world(Eigen::Vector3d(a, a + 0.5, 0.8 * a));
    double value = 0;
    Eigen::Vector3d g;
    ASSERT_TRUE(s.sample(x, &value, &g));
    ++inside;
    EXPECT_NEAR(value, ramp(x), 1e-3);
    EXPECT_LT((g - kSlope).norm(), 1e-3);
  }
  EXPECT_GT(inside, 5);
  double value = 0;
  Eigen::Vector3d g;
  EXPECT_FALSE(s.sample(v.geometry.to_world(Eigen::Vector3d(-3, 5, 5)), &value, &g));
  EXPECT_FALSE(s.sample(v.geometry.to_world(Eigen::Vector3d(5, 5, 30)), &value, &g));
}

TEST(GradientSampler, CroppingToTheNonZeroBoxChangesNoSample) {
  volume::Volume v = oblique_grid(24);
  for (int k = 6; k < 15; ++k)
    for (int j = 5; j < 17; ++j)
      for (int i = 7; i < 16; ++i)
        v.at(i, j, k) = static_cast<float>(ramp(v.geometry.to_world(Eigen::Vector3d(i, j, k))));
  const volume::GradientSampler cropped(v, 2), whole(v, 100);
  EXPECT_LT(cropped.volume().voxels.size(), whole.volume().voxels.size() / 4);
  EXPECT_EQ(whole.volume().voxels.size(), v.voxels.size());
  for (double a = 6.0; a < 16.0; a += 0.73) {
    const Eigen::Vector3d x = v.geometry.to_world(Eigen::Vector3d(a + 1, a, 0.9 * a + 1));
    double v1 = 0, v2 = 0;
    Eigen::Vector3d g1, g2;
    ASSERT_EQ(cropped.sample(x, &v1, &g1), whole.sample(x, &v2, &g2));
    EXPECT_NEAR(v1, v2, 1e-9);
    EXPECT_LT((g1 - g2).norm(), 1e-9);
  }
}

TEST(CropToNonzero, KeepsTheLabelledBoxWhereItWasAndEveryLabelledSample) {
  // A label block at voxels [7, 16) x [5, 17) x [6, 15) of an oblique grid: cropped with a
  // margin of one voxel it is 11 x 14 x 11 voxels whose world positions and labels are the
  // originals', and the labelled indicator reads the same everywhere, also beyond the crop.
  volume::Volume v = oblique_grid(24);
  for (int k = 6; k < 15; ++k)
    for (int j = 5; j < 17; ++j)
      for (int i = 7; i < 16; ++i) v.at(i, j, k) = static_cast<float>(1 + (i + j + k) % 5);
  const volume::Volume c = volume::crop_to_nonzero(v, 1);
  EXPECT_EQ(c.geometry.size, (std::array<int, 3>{11, 14, 11}));
  for (int k = 0; k < c.geometry.size[2]; ++k)
    for (int j = 0; j < c.geometry.size[1]; ++j)
      for (int i = 0; i < c.geometry.size[0]; ++i) {
        const Eigen::Vector3d x = c.geometry.to_world(Eigen::Vector3d(i, j, k));
        const Eigen::Vector3d ijk = v.geometry.to_voxel(x);
        ASSERT_LT((ijk - Eigen::Vector3d(i + 6, j + 4, k + 5)).norm(), 1e-9);
        ASSERT_EQ(c.at(i, j, k), v.at(i + 6, j + 4, k + 5));
      }
  for (double a = -2.0; a < 26.0; a += 0.61) {
    const Eigen::Vector3d x = v.geometry.to_world(Eigen::Vector3d(a + 0.3, 0.8 * a + 2, 0.7 * a + 1.1));
    EXPECT_NEAR(volume::labelled_fraction(c, x), volume::labelled_fraction(v, x), 1e-9) << a;
  }
  // All zero: the grid is kept.
  const volume::Volume empty = oblique_grid(5);
  EXPECT_EQ(volume::crop_to_nonzero(empty, 1).geometry.size, empty.geometry.size);
}

TEST(SteepVoxels, ChoosesTheSteepHalfAndThinsItToTheCount) {
  // x < 10: flat at 50; x >= 10: a ramp of 4 per mm. Unit grid at the origin.
  volume::Volume v;
  v.geometry.size = {20, 12, 12};
  v.voxels.assign(v.geometry.voxel_count(), 0.0f);
  for (int k = 0; k < 12; ++k)
    for (int j = 0; j < 12; ++j)
      for (int i = 0; i < 20; ++i) v.at(i, j, k) = i < 10 ? 50.0f : 50.0f + 4.0f * static_cast<float>(i - 9);
  const auto all = volume::steep_voxels(v, 0.45, 100000);
  ASSERT_FALSE(all.points.empty());
  for (const auto& p : all.points) EXPECT_GE(p.x(), 10.0);
  EXPECT_NEAR(all.threshold, 4.0, 1e-6);
  const auto some = volume::steep_voxels(v, 0.45, 100);
  EXPECT_LE(some.points.size(), 2 * std::size_t{100});
  EXPECT_GE(some.points.size(), std::size_t{100});
  for (std::size_t s = 0; s < some.points.size(); ++s)
    EXPECT_NEAR(some.values[s], 50.0 + 4.0 * (some.points[s].x() - 9), 1e-6);
  EXPECT_THROW(volume::steep_voxels(v, 0.0, 10), InvalidInputError);
}

// The masked box means equal resample_mean() of the masked image and of the 0/1 mask, on a
// coarser grid (one pass) and on a finer one (whose empty cells lie inside the input).
TEST(ResampleMeanInMask, EqualsTheMeansOfTheMaskedImageAndTheMask) {
  volume::Volume v = oblique_grid(20);
  std::vector<std::uint8_t> mask(v.voxels.size());
  for (int k = 0; k < v.geometry.size[2]; ++k)
    for (int j = 0; j < v.geometry.size[1]; ++j)
      for (int i = 0; i < v.geometry.size[0]; ++i) {
        const Eigen::Vector3d x = v.geometry.to_world(Eigen::Vector3d(i, j, k));
        v.at(i, j, k) = static_cast<float>(ramp(x) + 7 * std::sin(x[0]));
        mask[v.index(i, j, k)] = (x - Eigen::Vector3d(-3, 10, 15)).norm() < 9;
      }
  volume::Volume masked = v, flags = v;
  for (std::size_t q = 0; q < mask.size(); ++q) {
    flags.voxels[q] = mask[q];
    masked.voxels[q] *= flags.voxels[q];
  }
  int filled = 0;
  for (double spacing : {4.0, 0.7}) {
    const auto grid = volume::working_grid(v.geometry, spacing);
    volume::Volume product, share;
    volume::resample_mean_in_mask(v, mask, grid, &product, &share);
    EXPECT_EQ(product.voxels, volume::resample_mean(masked, grid).voxels) << spacing << " mm";
    EXPECT_EQ(share.voxels, volume::resample_mean(flags, grid).voxels) << spacing << " mm";
    for (float s : share.voxels) filled += s > 0;
  }
  EXPECT_GT(filled, 100);
  EXPECT_THROW(volume::resample_mean_in_mask(v, std::vector<std::uint8_t>(3),
                                             volume::working_grid(v.geometry, 4.0), &masked, &flags),
               InvalidInputError);
}
