// The slice pictures: the isovalue check (Fig. 4) and transfer's label overlay, on grids
// whose answer is known: the layout, where the contour and the labels fall.
#include "brainmatch/render/slices.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace brainmatch;

namespace {

// An axis-aligned 1 mm grid of 40 x 30 x 20 voxels with a value per voxel.
volume::Volume grid(const std::function<float(int, int, int)>& f) {
  volume::Volume v;
  v.geometry.size = {40, 30, 20};
  v.geometry.voxel_to_ras = Eigen::Matrix4d::Identity();
  v.voxels.resize(v.geometry.voxel_count());
  for (int k = 0; k < 20; ++k)
    for (int j = 0; j < 30; ++j)
      for (int i = 0; i < 40; ++i) v.at(i, j, k) = f(i, j, k);
  return v;
}

Rgb pixel(const RgbImage& im, int x, int y) {
  const std::size_t p = (static_cast<std::size_t>(y) * im.width + x) * 3;
  return {im.pixels[p], im.pixels[p + 1], im.pixels[p + 2]};
}

}  // namespace

TEST(SliceCheck, ThreeViewsSideBySideWithTheContourOfABall) {
  // A ball of radius 8 voxels around voxel (20, 15, 10).
  const auto ball =
      grid([](int i, int j, int k) { return std::hypot(i - 20.0, j - 15.0, k - 10.0) < 8 ? 100.0f : 10.0f; });
  const RgbImage im = render::render_isovalue_check(ball, 50, 2);
  // Axial 80 x 60, coronal 80 x 40, sagittal 60 x 40 pixels, gaps of 4.
  EXPECT_EQ(im.width, 80 + 4 + 80 + 4 + 60);
  EXPECT_EQ(im.height, 60);
  int red = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) red += pixel(im, x, y) == Rgb{255, 0, 0} ? 1 : 0;
  // The contour: three circles of radius 8 voxels = 16 pixels, about 2 pi 16 pixels each.
  EXPECT_GT(red, 3 * 60);
  EXPECT_LT(red, 3 * 2 * 140);
  const auto centre = pixel(im, 40, 30);  // the axial view's centre: inside, bright grey
  EXPECT_EQ(centre.r, centre.g);
  EXPECT_GT(centre.r, 200);
}

TEST(SliceCheck, LabelsAreDrawnOverTheirSlices) {
  const auto image = grid([](int, int, int) { return 50.0f; });
  // Label 7: a 6-voxel cube centred on (30, 10, 5); the slices pass through its centre.
  const auto labels = grid([](int i, int j, int k) {
    return std::abs(i - 30) <= 3 && std::abs(j - 10) <= 3 && std::abs(k - 5) <= 3 ? 7.0f : 0.0f;
  });
  const RgbImage im = render::render_label_slices(
      image, labels,
      [](int l) {
        return l == 7 ? Rgb{0, 255, 0} : Rgb{};
      },
      2, 1.0);
  ASSERT_EQ(im.width, 228);
  // Axial view (x right = +i, y down = -j): the cube's centre at pixel (61, 2 * (29 - 10) + 1).
  EXPECT_EQ(pixel(im, 61, 39), (Rgb{0, 255, 0}));
  // Far from the cube: the image alone, grey.
  const auto grey = pixel(im, 4, 4);
  EXPECT_EQ(grey.r, grey.g);
  EXPECT_EQ(grey.g, grey.b);
  // Coronal view starts at x = 84: the cube centre at (84 + 61, 2 * (19 - 5) + 1).
  EXPECT_EQ(pixel(im, 84 + 61, 29), (Rgb{0, 255, 0}));
}
