// The kept surface must enclose the tissue above the isovalue: a brain whose tissue above it is
// in two equal pieces gives a largest surface that encloses half of it (a warning, or a refusal
// where labelling is refused); one piece gives all of it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

#include "brainmatch/core/error.h"
#include "brainmatch/pipeline/surface_pipeline.h"
#include "brainmatch/testing/scratch.h"
#include "brainmatch/testing/shapes.h"
#include "brainmatch/volume/io.h"

using namespace brainmatch;

namespace {

// One body (an ellipsoid of 1885 ml, semi-axes 125, 60 and 60 mm: a brain's volume, its
// tissue 50-60 from the rim inward) on a background of 10, holding `cores` bright cores (100 at
// the centre, 40 less per 60 mm outward, to 45 mm) on the long axis; iso 80 cuts each at 30 mm.
std::filesystem::path body(int cores, const std::string& name) {
  const auto g = shapes::oblique_geometry({132, 66, 66}, {2.0, 2.0, 2.0}, Eigen::Matrix3d::Identity(), {0, 0, 0});
  std::vector<Eigen::Vector3d> centres;
  if (cores == 2) {
    centres = {{-64.0, 0, 0}, {64.0, 0, 0}};
  } else {
    centres = {{0, 0, 0}};
  }
  auto v = shapes::sample(g, [&](const Eigen::Vector3d& p) {
    const double e = Eigen::Vector3d(p[0] / 125.0, p[1] / 60.0, p[2] / 60.0).norm();
    if (e >= 1.0) return 10.0;
    double value = 60.0 - 10.0 * e;
    for (const auto& c : centres) {
      const double r = (p - c).norm();
      if (r < 45.0) value = std::max(value, 100.0 - 40.0 * r / 60.0);
    }
    return value;
  });
  const auto path = brainmatch::testing::scratch_path(name);
  volume::write_nifti(path, v);
  return path;
}

pipeline::SurfaceOptions options(bool refuse) {
  pipeline::SurfaceOptions o;
  o.quiet = true;
  o.isovalue.iso = 80.0;
  o.brainmask.skull_strip = brainmask::SkullStrip::kNo;
  o.brainmask.bias_correction = false;
  o.refuse_unlabelable = refuse;
  return o;
}

}  // namespace

TEST(SurfaceEnclosed, OnePieceIsEnclosedWhole) {
  const auto path = body(1, "enclosed_one.nii.gz");
  const auto r = pipeline::run_surface(path, options(false));
  std::filesystem::remove(path);
  EXPECT_GT(r.enclosed_share, 0.97);
  EXPECT_LT(r.enclosed_share, 1.03);
  EXPECT_TRUE(r.warnings.empty());
}

TEST(SurfaceEnclosed, TwoEqualPiecesGiveHalfAndAWarning) {
  const auto path = body(2, "enclosed_two.nii.gz");
  const auto r = pipeline::run_surface(path, options(false));
  EXPECT_NEAR(r.enclosed_share, 0.5, 0.02);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("encloses only 50 %"), std::string::npos) << r.warnings[0];
  // Where labelling is refused: one InvalidInputError naming the file.
  try {
    pipeline::run_surface(path, options(true));
    ADD_FAILURE() << "two bodies were not refused";
  } catch (const InvalidInputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(path.string() + ": the surface at isovalue 80 encloses only 50 %", 0), 0u) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos);
  }
  std::filesystem::remove(path);
}
