// Cortical thickness on head phantoms whose grey ribbon is known to be 3 mm thick (issue 13:
// the median within 0.2 mm of the truth), and the pial surface outside the white one.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "brainmatch/morphometry/thickness.h"
#include "brainmatch/phantom/phantom.h"
#include "brainmatch/pipeline/surface_pipeline.h"
#include "brainmatch/testing/scratch.h"
#include "brainmatch/volume/io.h"

using namespace brainmatch;

namespace {

struct Case {
  int seed;
  double voxel_mm;
  double noise;
};

class ThicknessPhantom : public ::testing::TestWithParam<Case> {};

TEST_P(ThicknessPhantom, MedianIsTheRibbonsThickness) {
  const Case c = GetParam();
  phantom::PhantomOptions o;
  o.seed = c.seed;
  o.voxel_mm = c.voxel_mm;
  o.head = true;
  o.noise = c.noise;
  o.grey_mm = 3.0;
  const phantom::Phantom p = phantom::make_phantom(o);
  const auto path = brainmatch::testing::scratch_path("thickness_phantom_" + std::to_string(c.seed) + ".nii.gz");
  volume::write_nifti(path, p.t1, volume::NiftiType::kFloat32);
  pipeline::SurfaceOptions so;
  so.quiet = true;
  so.pictures = false;
  so.threads = 2;
  const pipeline::SurfaceResult r = pipeline::run_surface(path, so);
  std::filesystem::remove(path);
  ASSERT_EQ(r.thickness.size(), r.hierarchy.levels.front().mesh.vertices.size());
  std::vector<double> t = r.thickness;
  std::sort(t.begin(), t.end());
  const double median = t[t.size() / 2];
  RecordProperty("median_mm", std::to_string(median));
  // Measured: 3.12 (seed 3, 1 mm), 3.13 (seed 5, 1 mm, 2 % noise), 3.17 (seed 6, 1.2 mm).
  EXPECT_NEAR(median, o.grey_mm, 0.2);
  // The pial surface lies outside the white one: it encloses more.
  EXPECT_GT(mesh::enclosed_volume(r.second_surface), mesh::enclosed_volume(r.hierarchy.levels.front().mesh));
  EXPECT_LT(t[t.size() / 20], t[t.size() * 19 / 20]);  // not a constant
}

INSTANTIATE_TEST_SUITE_P(SeedsGridsNoise, ThicknessPhantom,
                         ::testing::Values(Case{3, 1.0, 0.0}, Case{5, 1.0, 0.02}, Case{6, 1.2, 0.0}),
                         [](const ::testing::TestParamInfo<Case>& i) { return "Seed" + std::to_string(i.param.seed); });

}  // namespace
