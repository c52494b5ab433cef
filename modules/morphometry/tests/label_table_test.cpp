// Per-label morphometry with known answers: the two halves of a sphere under a shell 3 mm thick.
#include "brainmatch/morphometry/label_table.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "brainmatch/curvature/curvature.h"
#include "brainmatch/morphometry/thickness.h"
#include "brainmatch/testing/shapes.h"

namespace brainmatch::morphometry {
namespace {

TEST(LabelMorphometry, HalvesOfASphereUnderAShell) {
  const double r = 20.0, t = 3.0;
  const mesh::TriangleMesh white = shapes::icosphere(5, r);
  const mesh::TriangleMesh pial = shapes::icosphere(5, r + t);
  const curvature::Curvature c = curvature::compute_curvature(white);
  const std::vector<double> thickness = cortical_thickness(white, pial, 2);
  std::vector<int> labels;
  std::vector<double> depth;
  for (const auto& v : white.vertices) {
    labels.push_back(v.z() > 0 ? 1 : v.z() < 0 ? 2 : 0);
    depth.push_back(std::fabs(v.x()) / 10.0);  // a known field: mean 0.5 r / 10, max r / 10
  }
  const auto rows = label_morphometry(labels, c.area, thickness, c.mean, c.gaussian, depth);
  ASSERT_EQ(rows.size(), 2u);
  for (int l : {1, 2}) {
    const LabelMorphometry& m = rows.at(l);
    EXPECT_NEAR(m.area_mm2, 2 * M_PI * r * r, 0.02 * 2 * M_PI * r * r);  // less the equator's vertices (label 0)
    EXPECT_NEAR(m.thickness_mean_mm, t, 0.03);
    EXPECT_LT(m.thickness_std_mm, 0.03);
    EXPECT_NEAR(m.mean_curvature, 1 / r, 0.02 / r);
    EXPECT_NEAR(m.gaussian_curvature, 1 / (r * r), 0.02 / (r * r));
    // The half shell between radii 20 and 23: (2/3) pi (23^3 - 20^3) = 8729 mm^3.
    const double shell = 2.0 / 3.0 * M_PI * (std::pow(r + t, 3) - std::pow(r, 3));
    EXPECT_NEAR(m.grey_volume_mm3, shell, 0.02 * shell);
    EXPECT_NEAR(m.depth_mean_mm, 0.5 * r / 10.0, 0.02 * r / 10.0);  // the mean of |x| on a sphere is r / 2
    EXPECT_NEAR(m.depth_max_mm, r / 10.0, 0.01);
    EXPECT_GT(m.vertices, 4000);
  }
}

TEST(LabelMorphometry, ArraysOfDifferentLengthsAreRefused) {
  EXPECT_THROW(label_morphometry({1, 1}, {1, 1}, {1}, {0, 0}, {0, 0}, {0, 0}), std::invalid_argument);
}

}  // namespace
}  // namespace brainmatch::morphometry
