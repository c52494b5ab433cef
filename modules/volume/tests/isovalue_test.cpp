// Automatic isovalue: Otsu splits of brain-voxel intensities on synthetic tissue phantoms.
#include "brainmatch/volume/isovalue.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "brainmatch/core/error.h"
#include "brainmatch/volume/smooth.h"
#include "volume_test_util.h"

namespace brainmatch::volume {
namespace {

// Deterministic noise, uniform in [-amplitude, amplitude].
float noise(int i, int j, int k, float amplitude) {
  std::uint32_t h = static_cast<std::uint32_t>(i) * 73856093u ^ static_cast<std::uint32_t>(j) * 19349663u ^
                    static_cast<std::uint32_t>(k) * 83492791u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return amplitude * (static_cast<float>(h % 20001u) / 10000.0f - 1.0f);
}

// Nested spheres on a 1 mm grid: white matter (100) inside grey matter (60) inside, when
// csf_outer > grey_outer, a thin CSF shell (30); background 0. Radii in voxels.
struct Phantom {
  int n = 100;
  double white_outer = 25;
  double grey_outer = 44;
  double csf_outer = 46;
  float noise_amplitude = 3.0f;

  Volume make() const {
    const double c = (n - 1) / 2.0;
    return test::make_volume({n, n, n}, Eigen::Matrix4d::Identity(), [&](int i, int j, int k) {
      const double r = std::sqrt((i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c));
      float v = 0.0f;
      if (r < white_outer) {
        v = 100.0f;
      } else if (r < grey_outer) {
        v = 60.0f;
      } else if (r < csf_outer) {
        v = 30.0f;
      } else {
        return 0.0f;
      }
      return v + noise(i, j, k, noise_amplitude);
    });
  }
};

TEST(Isovalue, ThreeTissuesFindCsfClass) {
  const Phantom p;  // CSF shell 44..46 mm
  const Volume original = p.make();
  const Volume smoothed = smooth(original);
  const IsovalueChoice c = choose_isovalue(original, smoothed);
  ASSERT_EQ(c.fractions3.size(), 3u);
  EXPECT_LT(c.fractions3[0], 0.10) << "the CSF shell is a small share of the brain";
  EXPECT_TRUE(c.csf_class);
  EXPECT_GT(c.white, 60.0);
  EXPECT_LT(c.white, 100.0);
  // A CSF layer: the pial surface half-way between grey (60) and CSF (30), here 48.7 (the
  // CSF class's mean holds some partial volume).
  EXPECT_TRUE(c.csf_layer);
  EXPECT_GT(c.pial, 40.0);
  EXPECT_LT(c.pial, 52.0);
  EXPECT_EQ(c.iso, c.white) << "the white surface is the default";
  IsovalueOptions pial;
  pial.surface = SurfaceKind::kPial;
  const IsovalueChoice cp = choose_isovalue(original, smoothed, pial);
  EXPECT_EQ(cp.iso, c.pial);
  EXPECT_NE(cp.method.find("CSF means"), std::string::npos) << cp.method;
}

// A mask that reaches too far (a noisy background taken in, partial volume at its edge) adds
// dark voxels: the white isovalue, the split among the voxels above the tissue floor, stays
// where it was, while the plain 2-class Otsu threshold of all brain voxels falls.
TEST(Isovalue, WhiteDoesNotMoveWithDarkVoxelsTheMaskTookIn) {
  Phantom tight;
  tight.csf_outer = tight.grey_outer;  // a stripped brain
  const Volume a = tight.make();
  // The same brain with 4 voxels of faint background (value 3) around it inside the mask: 37 %
  // more brain voxels, all dark.
  Volume b = a;
  const double c = (tight.n - 1) / 2.0;
  long long added = 0, brain = 0;
  for (int k = 0; k < tight.n; ++k)
    for (int j = 0; j < tight.n; ++j)
      for (int i = 0; i < tight.n; ++i) {
        const double r = std::sqrt((i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c));
        brain += r < tight.grey_outer ? 1 : 0;
        if (r >= tight.grey_outer && r < tight.grey_outer + 4) {
          b.at(i, j, k) = 3.0f + noise(i, j, k, 1.0f);
          ++added;
        }
      }
  ASSERT_GT(static_cast<double>(added) / static_cast<double>(brain), 0.25);
  const IsovalueChoice ca = choose_isovalue(a, smooth(a));
  const IsovalueChoice cb = choose_isovalue(b, smooth(b));
  EXPECT_NEAR(cb.white, ca.white, 0.01 * ca.white) << "the white isovalue moved with the mask";
  EXPECT_LT(cb.otsu2, ca.otsu2 - 0.05 * ca.otsu2) << "the plain Otsu threshold should fall (else the case tests nothing)";
  EXPECT_GT(ca.tissue_floor, 0.0);
  IsovalueOptions plain;
  plain.tissue_floor = 0;
  EXPECT_EQ(choose_isovalue(b, smooth(b), plain).white, cb.otsu2) << "tissue_floor 0 is the plain split";
}

TEST(Isovalue, TwoTissuesHaveNoCsfClassAndPialAtHalfGreyMean) {
  Phantom p;
  p.csf_outer = p.grey_outer;  // skull-stripped: grey matter meets the background
  const Volume original = p.make();
  const Volume smoothed = smooth(original);
  IsovalueOptions o;
  o.surface = SurfaceKind::kPial;
  const IsovalueChoice c = choose_isovalue(original, smoothed, o);
  EXPECT_FALSE(c.csf_class) << "lowest 3-class share " << c.fractions3[0];
  EXPECT_GT(c.white, 60.0);
  EXPECT_LT(c.white, 100.0);
  EXPECT_NEAR(c.grey_mean, 60.0, 6.0);
  EXPECT_FALSE(c.csf_layer);
  EXPECT_DOUBLE_EQ(c.pial, 0.5 * c.tissue_grey_mean);
  EXPECT_NEAR(c.pial, 0.5 * 60.0, 0.1 * 30.0);
  EXPECT_EQ(c.iso, c.pial);
  EXPECT_NE(c.method.find("no CSF layer"), std::string::npos) << c.method;
}

TEST(Isovalue, IsoOverrideHonoured) {
  const Volume original = Phantom{}.make();
  IsovalueOptions o;
  o.iso = 42.5;
  const IsovalueChoice c = choose_isovalue(original, original, o);
  EXPECT_EQ(c.iso, 42.5);
  EXPECT_EQ(c.method, "given with --iso");
  EXPECT_GT(c.white, 60.0) << "the statistics are still reported";
  o.surface = SurfaceKind::kPial;
  EXPECT_EQ(choose_isovalue(original, original, o).iso, 42.5);

  // Too few brain voxels for statistics: an override still works, automatic does not.
  const Volume tiny = test::make_volume({6, 6, 6}, Eigen::Matrix4d::Identity(), test::index_value);
  EXPECT_EQ(choose_isovalue(tiny, tiny, o).iso, 42.5);
  EXPECT_THROW(choose_isovalue(tiny, tiny), InvalidInputError);
}

TEST(Isovalue, InvalidOptionsAreRefused) {
  IsovalueOptions o;
  o.iso = std::nan("");
  EXPECT_THROW(o.validate(), InvalidInputError);
  o = IsovalueOptions{};
  o.bins = 8;
  EXPECT_THROW(o.validate(), InvalidInputError);
  o = IsovalueOptions{};
  o.pial_fraction = 1.5;
  EXPECT_THROW(o.validate(), InvalidInputError);
}

// Two Gaussian peaks of `weight` at `centres` over bins 0..99 (centre of bin b is b).
std::vector<double> peaks(const std::vector<double>& at, const std::vector<double>& weight, double sigma) {
  std::vector<double> counts(100, 0.0);
  for (int b = 0; b < 100; ++b)
    for (std::size_t p = 0; p < at.size(); ++p)
      counts[b] += weight[p] * std::exp(-0.5 * (b - at[p]) * (b - at[p]) / (sigma * sigma));
  return counts;
}

std::vector<double> bin_centres() {
  std::vector<double> c(100);
  for (int b = 0; b < 100; ++b) c[b] = b;
  return c;
}

TEST(Otsu, TwoPeakHistogramSplitsBetweenPeaks) {
  // Equal symmetric peaks at 20 and 70: by symmetry the split is at the midpoint, 45
  // (bins [0, 45] form the lower class: k = 45 or 46).
  const auto split = otsu_split(peaks({20, 70}, {1000, 1000}, 4), bin_centres(), 2);
  ASSERT_EQ(split.size(), 1u);
  EXPECT_GE(split[0], 45);
  EXPECT_LE(split[0], 46);
  // Unequal peaks: still strictly between them.
  const auto uneven = otsu_split(peaks({20, 70}, {3000, 500}, 4), bin_centres(), 2);
  EXPECT_GT(uneven[0], 30);
  EXPECT_LT(uneven[0], 60);
}

TEST(Otsu, ThreePeakHistogramSplitsBetweenEachPair) {
  const auto split = otsu_split(peaks({15, 50, 85}, {500, 1000, 800}, 3), bin_centres(), 3);
  ASSERT_EQ(split.size(), 2u);
  EXPECT_GT(split[0], 22);
  EXPECT_LT(split[0], 43);
  EXPECT_GT(split[1], 57);
  EXPECT_LT(split[1], 78);
}

TEST(Otsu, RefusesOtherClassCountsAndSingleValue) {
  const auto counts = peaks({20, 70}, {1, 1}, 4);
  EXPECT_THROW(otsu_split(counts, bin_centres(), 4), InvalidInputError);
  std::vector<double> one(100, 0.0);
  one[10] = 50;
  EXPECT_THROW(otsu_split(one, bin_centres(), 2), InvalidInputError);
}

}  // namespace
}  // namespace brainmatch::volume
