// Brain masks with known answers: balls, head phantoms whose brain is known, stripped
// phantoms with a noisy background, masks given on other grids.
#include "brainmatch/brainmask/brainmask.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <random>

#include "../src/morphology.h"
#include "../src/voxels.h"
#include "brainmatch/core/error.h"
#include "brainmatch/phantom/phantom.h"
#include "brainmatch/testing/scratch.h"
#include "brainmatch/testing/shapes.h"
#include "brainmatch/volume/io.h"
#include "brainmatch/volume/resample.h"

namespace brainmatch::brainmask {
namespace {

Mask truth_of(const phantom::Phantom& p) {
  Mask m;
  m.geometry = p.brain_mask.geometry;
  m.inside.resize(p.brain_mask.voxels.size());
  for (std::size_t q = 0; q < m.inside.size(); ++q) m.inside[q] = p.brain_mask.voxels[q] > 0.5f;
  return m;
}

// Share of the truth's voxels inside `mask`.
double kept(const Mask& mask, const Mask& truth) {
  long long both = 0, n = 0;
  for (std::size_t q = 0; q < truth.inside.size(); ++q) {
    n += truth.inside[q];
    both += truth.inside[q] && mask.inside[q];
  }
  return static_cast<double>(both) / static_cast<double>(n);
}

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
  EXPECT_EQ(eroded, detail::fill_holes(eroded, g));  // a ball has no holes
  // A hollow ball is filled.
  detail::Bits shell(g.count());
  for (std::size_t q = 0; q < shell.size(); ++q) shell[q] = ball[q] && !eroded[q];
  EXPECT_EQ(detail::fill_holes(shell, g), ball);
}

// The background a voxel at a time from the grid's faces (the plain flood fill that the
// run-at-a-time fill_holes replaced): what is not reached is the filled set.
detail::Bits filled_by_voxels(const detail::Bits& bits, const detail::Grid& g) {
  const int nx = g.size[0], ny = g.size[1], nz = g.size[2];
  detail::Bits outside(bits.size(), 0);
  std::vector<std::array<int, 3>> stack;
  const auto seed = [&](int i, int j, int k) {
    if (i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz) return;
    const std::size_t q = i + static_cast<std::size_t>(nx) * (j + static_cast<std::size_t>(ny) * k);
    if (bits[q] || outside[q]) return;
    outside[q] = 1;
    stack.push_back({i, j, k});
  };
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1) seed(i, j, k);
  while (!stack.empty()) {
    const auto [i, j, k] = stack.back();
    stack.pop_back();
    seed(i - 1, j, k);
    seed(i + 1, j, k);
    seed(i, j - 1, k);
    seed(i, j + 1, k);
    seed(i, j, k - 1);
    seed(i, j, k + 1);
  }
  detail::Bits out(bits.size());
  for (std::size_t q = 0; q < bits.size(); ++q) out[q] = !outside[q];
  return out;
}

// The counting selection (images) and nth_element (small sets) give nth_element's value, also
// with negative values, zeros of both signs, repeated values and infinities.
TEST(Voxels, KthSmallestIsNthElement) {
  std::mt19937 rng(7);
  for (std::size_t n : {std::size_t{1}, std::size_t{1000}, std::size_t{70000}, std::size_t{300000}}) {
    std::vector<float> v(n);
    std::normal_distribution<float> gauss(100.f, 400.f);
    for (std::size_t q = 0; q < n; ++q)
      v[q] = q % 5 == 0 ? 0.f : q % 7 == 0 ? std::round(gauss(rng)) : gauss(rng);
    if (n > 10) {
      v[3] = -0.f;
      v[4] = std::numeric_limits<float>::infinity();
      v[6] = -std::numeric_limits<float>::infinity();
    }
    std::vector<float> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    for (double q : {0.0, 0.5, 2.0, 20.0, 50.0, 75.0, 98.0, 99.9, 100.0}) {
      const auto k = static_cast<std::size_t>(std::floor(q / 100.0 * static_cast<double>(n - 1)));
      EXPECT_EQ(detail::kth_smallest(v, k), sorted[k]) << n << " values, k " << k;
      EXPECT_EQ(detail::percentile(v, q), static_cast<double>(sorted[k]));
    }
  }
}

// Random sets of every density (mazes of runs with enclosed pockets, walls that touch the
// faces), and grids one voxel thin: the same filled set as a voxel at a time.
TEST(Morphology, FillHolesEqualsAVoxelAtATimeFloodFill) {
  std::mt19937 rng(20030501);
  const std::vector<std::array<int, 3>> sizes = {{23, 19, 17}, {1, 9, 7}, {8, 1, 5}, {6, 7, 1}, {40, 3, 30}};
  int holes = 0;
  for (const auto& size : sizes)
    for (double density : {0.1, 0.3, 0.45, 0.6, 0.8}) {
      detail::Grid g;
      g.size = size;
      g.spacing = Eigen::Vector3d(1, 1, 1);
      detail::Bits bits(g.count());
      std::bernoulli_distribution on(density);
      for (auto& b : bits) b = on(rng);
      const auto expected = filled_by_voxels(bits, g);
      EXPECT_EQ(detail::fill_holes(bits, g), expected)
          << size[0] << "x" << size[1] << "x" << size[2] << " at " << density;
      holes += expected != bits;
    }
  EXPECT_GT(holes, 5);  // the sets had holes to fill
}

// Erosion and dilation work in the set's bounding box; they must give what the distances over
// the whole grid give, also for sets that touch the grid's border, by brute force.
TEST(Morphology, ErosionAndDilationEqualBruteForceBalls) {
  detail::Grid g;
  g.size = {23, 19, 17};
  g.spacing = Eigen::Vector3d(1.0, 1.2, 1.5);
  std::mt19937 rng(5);
  auto pick = [&](int lo) { return static_cast<double>(lo + static_cast<int>(rng() % 10)); };
  detail::Bits bits(g.count(), 0);
  auto at = [&](int i, int j, int k) { return i + g.size[0] * (j + static_cast<std::size_t>(g.size[1]) * k); };
  for (int blob = 0; blob < 3; ++blob) {  // one blob on the border, two inside
    const Eigen::Vector3d c(blob == 0 ? 0.0 : pick(6), pick(4), pick(3));
    for (int k = 0; k < g.size[2]; ++k)
      for (int j = 0; j < g.size[1]; ++j)
        for (int i = 0; i < g.size[0]; ++i)
          if ((Eigen::Vector3d(i, j * 1.2, k * 1.5) - Eigen::Vector3d(c[0], c[1] * 1.2, c[2] * 1.5)).norm() < 5.0)
            bits[at(i, j, k)] = 1;
  }
  for (const double r : {1.0, 2.5, 4.0}) {
    detail::Bits eroded(g.count(), 0), dilated(g.count(), 0);
    for (int k = 0; k < g.size[2]; ++k)
      for (int j = 0; j < g.size[1]; ++j)
        for (int i = 0; i < g.size[0]; ++i) {
          double to_out = 1e30, to_in = 1e30;  // squared distances to the nearest voxel out / in
          for (int c = 0; c < g.size[2]; ++c)
            for (int b = 0; b < g.size[1]; ++b)
              for (int a = 0; a < g.size[0]; ++a) {
                const double d2 = (Eigen::Vector3d(a - i, (b - j) * 1.2, (c - k) * 1.5)).squaredNorm();
                (bits[at(a, b, c)] ? to_in : to_out) = std::min(bits[at(a, b, c)] ? to_in : to_out, d2);
              }
          eroded[at(i, j, k)] = bits[at(i, j, k)] && to_out > r * r;
          dilated[at(i, j, k)] = to_in <= r * r;
        }
    EXPECT_EQ(detail::erode(bits, g, r, 2), eroded) << "r " << r;
    EXPECT_EQ(detail::dilate(bits, g, r, 2), dilated) << "r " << r;
  }
  EXPECT_EQ(detail::dilate(detail::Bits(g.count(), 0), g, 2.0, 1), detail::Bits(g.count(), 0));
}

// The public dilation on an oblique, anisotropic grid: one voxel grows into the ball of voxel
// centres within r mm along the grid's own axes (the spacing is what counts, not the turn).
TEST(Morphology, ADilatedMaskIsTheBallOfItsVoxel) {
  brainmask::Mask m;
  m.geometry.size = {15, 13, 11};
  const Eigen::Vector3d spacing(1.0, 1.3, 1.7);
  const Eigen::AngleAxisd turn(0.4, Eigen::Vector3d(1, 2, 3).normalized());
  m.geometry.voxel_to_ras.topLeftCorner<3, 3>() = turn.toRotationMatrix() * spacing.asDiagonal();
  m.geometry.voxel_to_ras.topRightCorner<3, 1>() = Eigen::Vector3d(-10, 4, 7);
  m.inside.assign(m.geometry.voxel_count(), 0);
  const auto at = [&](int i, int j, int k) { return i + 15 * (j + static_cast<std::size_t>(13) * k); };
  m.inside[at(7, 6, 5)] = 1;
  for (const double r : {0.0, 2.0, 3.5}) {
    const brainmask::Mask d = brainmask::dilate(m, r, 2);
    EXPECT_EQ(brainmask::dilate(m, r, 1).inside, d.inside);
    long long wrong = 0, count = 0;
    for (int k = 0; k < 11; ++k)
      for (int j = 0; j < 13; ++j)
        for (int i = 0; i < 15; ++i) {
          const double mm =
              (m.geometry.to_world(Eigen::Vector3d(i, j, k)) - m.geometry.to_world(Eigen::Vector3d(7, 6, 5)))
                  .norm();
          wrong += d.inside[at(i, j, k)] != (mm <= r + 1e-9);
          count += d.inside[at(i, j, k)];
        }
    EXPECT_EQ(wrong, 0) << r;
    EXPECT_GT(count, r > 0 ? 10 : 0) << r;
  }
  EXPECT_THROW(brainmask::dilate(m, -1, 1), InvalidInputError);
}

struct HeadCase {
  std::uint64_t seed;
  double oblique_deg;
  Eigen::Vector3d spacing;
  double noise, bias;
};

class HeadPhantom : public ::testing::TestWithParam<HeadCase> {};

TEST_P(HeadPhantom, MaskMatchesTheKnownBrain) {
  const HeadCase& c = GetParam();
  phantom::PhantomOptions o;
  o.seed = c.seed;
  o.head = true;
  o.oblique_deg = c.oblique_deg;
  o.spacing = c.spacing;
  o.noise = c.noise;
  o.bias = c.bias;
  o.deform_mm = 4;
  const phantom::Phantom p = phantom::make_phantom(o);
  volume::Volume t1 = p.t1;
  const BrainMask r = prepare_brain(t1, {}, 2);
  EXPECT_EQ(r.decision, "head") << r.evidence.reason;
  EXPECT_TRUE(r.evidence.looks_like_head);
  EXPECT_TRUE(r.registration.ran);
  const Mask truth = truth_of(p);
  EXPECT_GE(dice(r.mask, truth), 0.97);
  EXPECT_GE(kept(r.mask, truth), 0.995);
  // Everything outside the brain is background now: the scalp is gone.
  for (std::size_t q = 0; q < t1.voxels.size(); ++q)
    if (!r.mask.inside[q]) {
      ASSERT_EQ(t1.voxels[q], 0.0f);
    }
}

std::string case_name(const ::testing::TestParamInfo<HeadCase>& info) {
  return "Seed" + std::to_string(info.param.seed);
}

INSTANTIATE_TEST_SUITE_P(SeedsGridsNoiseBias, HeadPhantom,
                         ::testing::Values(HeadCase{3, 20, Eigen::Vector3d(1.2, 1.4, 1.6), 0.04, 0.15},
                                           HeadCase{7, -35, Eigen::Vector3d(1.5, 1.5, 1.5), 0.03, 0.2},
                                           HeadCase{11, 60, Eigen::Vector3d(1.0, 1.3, 2.0), 0.05, 0.1}),
                         case_name);

// Spread (98th over 2nd percentile, minus 1) of the ratio of two images over the white
// matter of `reference`, after 5 mm box smoothing of both (so noise does not count).
double field_spread(const volume::Volume& image, const volume::Volume& reference, double white) {
  const auto& s = reference.geometry.size;
  std::vector<float> ratio;
  for (int k = 3; k + 3 < s[2]; k += 2)
    for (int j = 3; j + 3 < s[1]; j += 2)
      for (int i = 3; i + 3 < s[0]; i += 2) {
        double a = 0, b = 0;
        bool wm = true;
        for (int dk = -1; dk <= 1; ++dk)
          for (int dj = -1; dj <= 1; ++dj)
            for (int di = -1; di <= 1; ++di) {
              const double r = reference.at(i + di, j + dj, k + dk);
              wm = wm && r >= white - 1e-3;
              a += image.at(i + di, j + dj, k + dk);
              b += r;
            }
        if (wm) ratio.push_back(static_cast<float>(a / b));
      }
  if (ratio.size() < 100) return -1;
  std::sort(ratio.begin(), ratio.end());
  return ratio[ratio.size() * 98 / 100] / ratio[ratio.size() * 2 / 100] - 1.0;
}

// A planted field of +-30 % (at most, over the grid) on a noisy phantom: N4 removes most
// of it; the same phantom without a field is left as it is (its field is within N4's error).
TEST(BiasCorrection, RemovesMostOfAPlantedField) {
  phantom::PhantomOptions o;
  o.seed = 4;
  o.oblique_deg = 30;
  const phantom::Phantom flat = phantom::make_phantom(o);  // noise-free, no field: the reference
  o.noise = 0.02;
  o.bias = 0.3;
  const phantom::Phantom biased = phantom::make_phantom(o);
  const double before = field_spread(biased.t1, flat.t1, o.white_intensity);
  volume::Volume t1 = biased.t1;
  const BrainMask r = prepare_brain(t1, {}, 2);
  EXPECT_TRUE(r.bias.applied) << r.bias.skipped_because;
  const double after = field_spread(t1, flat.t1, o.white_intensity);
  std::printf("planted field spread over the white matter %.3f, after N4 %.3f\n", before, after);
  EXPECT_GT(before, 0.1);
  EXPECT_LT(after, 0.4 * before);
  o.bias = 0;
  volume::Volume unbiased = phantom::make_phantom(o).t1;
  const BrainMask u = prepare_brain(unbiased, {}, 2);
  EXPECT_FALSE(u.bias.applied);
  EXPECT_LT(u.bias.field_p98 / u.bias.field_p2 - 1.0, 0.10);
}

// A skull-stripped phantom (no head) with Rician noise added to its zero background.
TEST(StrippedPhantom, NoisyBackgroundGivesTheBrainNotTheGrid) {
  phantom::PhantomOptions o;
  o.seed = 5;
  o.oblique_deg = 15;
  o.bias = 0.15;
  const phantom::Phantom p = phantom::make_phantom(o);
  Mask clean;
  clean.geometry = p.t1.geometry;
  clean.inside.resize(p.t1.voxels.size());
  for (std::size_t q = 0; q < clean.inside.size(); ++q) clean.inside[q] = p.t1.voxels[q] > 0;
  volume::Volume t1 = p.t1;
  std::mt19937_64 rng(17);
  std::normal_distribution<double> n(0.0, 0.04 * o.white_intensity);
  for (auto& v : t1.voxels) {
    const double re = v + n(rng), im = n(rng);
    v = static_cast<float>(std::sqrt(re * re + im * im));
  }
  const BrainMask r = prepare_brain(t1, {}, 2);
  EXPECT_EQ(r.decision, "stripped") << r.evidence.reason;
  EXPECT_GT(r.evidence.background_level, 0.0);
  EXPECT_LT(r.mask.count(), static_cast<long long>(0.6 * static_cast<double>(t1.voxels.size())));
  EXPECT_GE(dice(r.mask, clean), 0.98);
  EXPECT_GE(kept(r.mask, truth_of(p)), 0.999);  // the whole pial envelope
}

// A sharp-edged ball of known radius (a stripped brain's cut edge) in a background of Rician
// noise: the foreground is the ball, without the shell a voxel wide that thresholding the
// smoothed image alone let in (the smoothing spreads the edge outwards, far above the noise).
TEST(StrippedBall, NoisyBackgroundAddsNoShellAroundASharpEdge) {
  volume::Volume t1;
  t1.geometry.size = {64, 64, 64};
  t1.voxels.assign(64 * 64 * 64, 0.0f);
  Mask ball;
  ball.geometry = t1.geometry;
  ball.inside.assign(t1.voxels.size(), 0);
  std::mt19937_64 rng(23);
  std::normal_distribution<double> n(0.0, 0.03 * 100.0);
  std::size_t q = 0;
  for (int k = 0; k < 64; ++k)
    for (int j = 0; j < 64; ++j)
      for (int i = 0; i < 64; ++i, ++q) {
        const bool in = Eigen::Vector3d(i - 31.5, j - 31.5, k - 31.5).norm() < 24.0;
        ball.inside[q] = in;
        const double re = (in ? 100.0 : 0.0) + n(rng), im = n(rng);
        t1.voxels[q] = static_cast<float>(std::sqrt(re * re + im * im));
      }
  const double background = estimate_background(t1);
  EXPECT_GT(background, 0.0);
  EXPECT_LT(background, 20.0);
  const Mask fg = foreground_mask(t1, background);
  long long extra = 0, missed = 0;
  for (std::size_t p = 0; p < ball.inside.size(); ++p) {
    extra += fg.inside[p] && !ball.inside[p] ? 1 : 0;
    missed += ball.inside[p] && !fg.inside[p] ? 1 : 0;
  }
  const double truth = static_cast<double>(ball.count());
  // Measured: 12.2 % of the ball outside it with the smoothed threshold alone; under 1 % with both.
  EXPECT_LT(static_cast<double>(extra) / truth, 0.01);
  EXPECT_LT(static_cast<double>(missed) / truth, 0.001);
}

TEST(GivenMask, AnotherGridGivesTheSameMaskWithinAVoxel) {
  phantom::PhantomOptions o;
  o.seed = 9;
  o.oblique_deg = 25;
  const phantom::Phantom p = phantom::make_phantom(o);
  const Mask truth = truth_of(p);
  // The truth carried onto a coarser, differently oriented grid, then read back onto the T1's.
  volume::VolumeGeometry other = volume::working_grid(p.t1.geometry, 1.1);
  other.voxel_to_ras.topLeftCorner<3, 3>() = shapes::rotation(-30, Eigen::Vector3d(0, 1, 1)) * 1.1;
  other.voxel_to_ras.topRightCorner<3, 1>() =
      p.t1.geometry.to_world(
          0.5 * Eigen::Vector3d(p.t1.geometry.size[0], p.t1.geometry.size[1], p.t1.geometry.size[2])) -
      other.voxel_to_ras.topLeftCorner<3, 3>() * Eigen::Vector3d(130, 130, 130) * 0.5;
  other.size = {130, 130, 130};
  volume::Volume moved = volume::resample_linear(mask_volume(truth), other);
  for (auto& v : moved.voxels) v = v >= 0.5f ? 1.0f : 0.0f;
  const auto path = testing::scratch_path("given-mask.nii.gz");
  volume::write_nifti(path, moved, volume::NiftiType::kUint8);
  volume::Volume t1 = p.t1;
  BrainMaskOptions bo;
  bo.mask_file = path;
  const BrainMask r = prepare_brain(t1, bo, 1);
  std::filesystem::remove(path);
  EXPECT_EQ(r.decision, "given");
  EXPECT_GE(dice(r.mask, truth), 0.97);
  // Every disagreement lies within one voxel of the truth's border.
  detail::Grid g;
  g.size = truth.geometry.size;
  g.spacing = truth.geometry.spacing();
  const auto inner = detail::squared_distance(truth.inside, g, 0, 1);
  const auto outer = detail::squared_distance(truth.inside, g, 1, 1);
  const double reach = std::pow(1.01 * g.spacing.maxCoeff() + 1.1, 2);
  for (std::size_t q = 0; q < truth.inside.size(); ++q)
    if (r.mask.inside[q] != truth.inside[q]) {
      ASSERT_LE(std::min(inner[q], outer[q]), reach) << q;
    }
}

TEST(GivenMask, ThatCoversNoVoxelIsRefused) {
  phantom::PhantomOptions o;
  const phantom::Phantom p = phantom::make_phantom(o);
  volume::Volume far = p.brain_mask;
  far.geometry.voxel_to_ras(0, 3) += 1000;  // another place in the world
  const auto path = testing::scratch_path("far-mask.nii.gz");
  volume::write_nifti(path, far, volume::NiftiType::kUint8);
  volume::Volume t1 = p.t1;
  BrainMaskOptions bo;
  bo.mask_file = path;
  EXPECT_THROW(prepare_brain(t1, bo, 1), InvalidInputError);
  std::filesystem::remove(path);
  bo.mask_file = testing::scratch_path("missing-mask.nii.gz");
  EXPECT_THROW(bo.validate(), InvalidInputError);
}

// An ellipsoid with a brain's extents (140 x 170 x 120 mm, oblique 1.2 mm voxels) is both
// hemispheres; its left half is not, and labelling_problem says so.
TEST(WidthToLength, OneHemisphereIsNarrowerThanAnyWholeBrain) {
  Mask m;
  m.geometry.size = {150, 170, 120};
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  m.geometry.voxel_to_ras.topLeftCorner<3, 3>() = 1.2 * r;
  m.geometry.voxel_to_ras.topRightCorner<3, 1>() = -m.geometry.voxel_to_ras.topLeftCorner<3, 3>() *
                                                   Eigen::Vector3d(75, 85, 60);
  m.inside.assign(m.geometry.voxel_count(), 0);
  Mask half = m;
  for (int k = 0; k < 120; ++k)
    for (int j = 0; j < 170; ++j)
      for (int i = 0; i < 150; ++i) {
        const Eigen::Vector3d w = m.geometry.to_world(Eigen::Vector3d(i, j, k));
        const double e = std::pow(w.x() / 70, 2) + std::pow(w.y() / 85, 2) + std::pow(w.z() / 60, 2);
        const std::size_t at = static_cast<std::size_t>(i) + 150u * (static_cast<std::size_t>(j) + 170u * k);
        m.inside[at] = e <= 1 ? 1 : 0;
        half.inside[at] = e <= 1 && w.x() < 0 ? 1 : 0;
      }
  double width = 0, length = 0;
  const double whole = width_to_length(m, &width, &length);
  EXPECT_NEAR(whole, 140.0 / 170.0, 0.05) << width << " x " << length;
  EXPECT_GT(whole, kMinWidthToLength);
  EXPECT_LT(width_to_length(half), kMinWidthToLength);
  EXPECT_NEAR(width_to_length(half), 0.5 * whole, 0.08);
  BrainMask b;
  b.mask = half;
  b.brain_ml = 1200;
  EXPECT_NE(labelling_problem(b).find("one hemisphere"), std::string::npos) << labelling_problem(b);
  b.mask = m;
  EXPECT_EQ(labelling_problem(b).find("one hemisphere"), std::string::npos) << labelling_problem(b);
}

TEST(FrontEnd, LeavesASignedFieldAlone) {
  const auto g =
      shapes::oblique_geometry({40, 40, 40}, Eigen::Vector3d(1, 1, 1),
                               shapes::rotation(10, Eigen::Vector3d(1, 0, 0)), Eigen::Vector3d::Zero());
  volume::Volume v = shapes::sample(
      g, [](const Eigen::Vector3d& p) { return shapes::sphere_field(p, Eigen::Vector3d::Zero(), 10); });
  const volume::Volume before = v;
  const BrainMask r = prepare_brain(v, {}, 1);
  EXPECT_EQ(r.decision, "none");
  EXPECT_FALSE(r.bias.applied);
  EXPECT_EQ(v.voxels, before.voxels);
}

}  // namespace
}  // namespace brainmatch::brainmask
