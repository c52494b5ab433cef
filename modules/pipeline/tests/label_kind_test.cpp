// The atlas label kind decided from the label map: a solid label volume (AAL-like) is a volume
// atlas, a ribbon 3 mm thick (DKT-like) is a surface atlas, on any voxel size.
#include <gtest/gtest.h>

#include <cmath>

#include "brainmatch/pipeline/transfer_pipeline.h"

namespace brainmatch::pipeline {
namespace {

// Labels 1 (x < centre) and 2 (x >= centre) between radii `inner` and `outer` mm of the
// centre of an n^3 grid of `spacing` mm.
volume::Volume shell_labels(int n, double spacing, double inner, double outer) {
  volume::Volume v;
  v.geometry.size = {n, n, n};
  v.geometry.voxel_to_ras = Eigen::Matrix4d::Identity();
  for (int a = 0; a < 3; ++a) v.geometry.voxel_to_ras(a, a) = spacing;
  v.voxels.assign(static_cast<std::size_t>(n) * n * n, 0.0f);
  const double c = (n - 1) / 2.0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double r = spacing * std::sqrt((i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c));
        if (r >= inner && r < outer) v.at(i, j, k) = i < c ? 1.0f : 2.0f;
      }
  return v;
}

TEST(LabelKind, SolidLabelsAreAVolumeAtlasAndARibbonIsNot) {
  // A labelled ball of radius 30 mm: all but a 2 mm rind is interior (1 - (28/30)^3 ~ 0.19
  // is rind, less with the box test's corners).
  const double solid = label_interior_share(shell_labels(70, 1.0, 0.0, 30.0));
  EXPECT_GT(solid, 0.7);
  EXPECT_GE(solid, kVolumeAtlasInteriorShare);
  // A cortex-like ribbon 3 mm thick: no voxel has 2 mm of labels on both sides along all axes.
  const double ribbon = label_interior_share(shell_labels(70, 1.0, 26.0, 29.0));
  EXPECT_LT(ribbon, 0.02);
  EXPECT_LT(ribbon, kVolumeAtlasInteriorShare);
  // The same shapes on a 0.5 mm grid give the same answers (the box is in millimetres).
  EXPECT_GT(label_interior_share(shell_labels(140, 0.5, 0.0, 30.0)), 0.7);
  EXPECT_LT(label_interior_share(shell_labels(140, 0.5, 26.0, 29.0)), 0.02);
  // Nothing labelled: share 0, not a division by zero.
  EXPECT_EQ(label_interior_share(shell_labels(20, 1.0, 100.0, 101.0)), 0.0);
}

}  // namespace
}  // namespace brainmatch::pipeline
