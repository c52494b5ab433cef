// The project's label palette and colour blending.
#include "brainmatch/core/colour.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace brainmatch {
namespace {

TEST(LabelColour, ZeroIsLightGreyAndIdsAreStable) {
  const Rgb zero = label_colour(0);
  EXPECT_EQ(zero.r, zero.g);
  EXPECT_EQ(zero.g, zero.b);
  EXPECT_GT(zero.r, 180);
  EXPECT_EQ(label_colour(17), label_colour(17));
  EXPECT_EQ(label_colour(1), label_colour(129));  // cycles after 128
}

TEST(LabelColour, FirstSixtyLabelsAreWellSeparatedAndNotGrey) {
  const auto dist = [](Rgb a, Rgb b) {
    return std::sqrt(std::pow(a.r - b.r, 2) + std::pow(a.g - b.g, 2) + std::pow(a.b - b.b, 2));
  };
  double closest = 1e9;
  for (int a = 1; a <= 60; ++a) {
    const Rgb ca = label_colour(a);
    EXPECT_GE(std::max({ca.r, ca.g, ca.b}) - std::min({ca.r, ca.g, ca.b}), 60) << a;
    EXPECT_GT(dist(ca, label_colour(0)), 60) << a;
    for (int b = 1; b < a; ++b) closest = std::min(closest, dist(ca, label_colour(b)));
  }
  EXPECT_GT(closest, 40);
}

TEST(Lerp, HitsEndpointsAndRoundsTheMiddle) {
  const Rgb a{0, 100, 255}, b{255, 100, 0};
  EXPECT_EQ(lerp(a, b, 0), a);
  EXPECT_EQ(lerp(a, b, 1), b);
  EXPECT_EQ(lerp(a, b, 2), b);
  EXPECT_EQ(lerp(a, b, 0.5), (Rgb{128, 100, 128}));
}
}  // namespace
}  // namespace brainmatch
