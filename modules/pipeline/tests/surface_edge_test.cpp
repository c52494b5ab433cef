// A brain cut by the edge of the field of view: the isosurface is closed along the edge (one
// voxel of padding), so the hierarchy can be built, and no vertex leaves the padded box.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "brainmatch/mesh/triangle_mesh.h"
#include "brainmatch/pipeline/surface_pipeline.h"
#include "brainmatch/testing/scratch.h"
#include "brainmatch/testing/shapes.h"
#include "brainmatch/volume/io.h"

using namespace brainmatch;

TEST(SurfaceEdge, ABallCutByTheImageEdgeGivesAClosedSurface) {
  const auto geometry =
      shapes::oblique_geometry({40, 44, 36}, {1.1, 1.0, 1.3}, shapes::rotation(17.0, {1, 2, 2}), {2, -3, 5});
  const Eigen::Vector3d centre = geometry.to_world(Eigen::Vector3d(4, 22, 18));  // near the i = 0 face
  auto v = shapes::sample(geometry,
                          [&](const Eigen::Vector3d& p) { return shapes::sphere_field(p, centre, 14.0); });
  const auto path = brainmatch::testing::scratch_path("edge_ball.nii.gz");
  volume::write_nifti(path, v);
  pipeline::SurfaceOptions o;
  o.quiet = true;
  o.isovalue.iso = 0.0;
  const auto r = pipeline::run_surface(path, o);
  std::filesystem::remove(path);
  const auto& m = r.hierarchy.levels[0].mesh;
  const auto t = mesh::analyze_topology(m);
  EXPECT_TRUE(t.is_closed_manifold());
  EXPECT_EQ(t.genus(), 0);
  double low = 1e9;
  for (const auto& p : m.vertices) low = std::min(low, geometry.to_voxel(p)[0]);
  EXPECT_GE(low, -1.0 - 1e-6);  // on the padding plane at most
  EXPECT_LT(low, 0.0);          // the cut face lies between the edge voxel and the padding
}

// The brain-mask picture and the viewer's T1 are drawn beside N4 with two threads and in line
// with one: the same bytes either way, also where the front end has no mask step (an image
// with negative intensities) and for a magnitude image whose mask it decides.
TEST(SurfaceEdge, TheBrainMaskPicturesAreTheSameOnOneAndTwoThreads) {
  const auto geometry =
      shapes::oblique_geometry({48, 48, 44}, {1.0, 1.1, 1.0}, shapes::rotation(9.0, {2, 1, 1}), {1, 2, -3});
  const Eigen::Vector3d centre = geometry.to_world(Eigen::Vector3d(24, 24, 22));
  for (const double offset : {0.0, 20.0}) {  // signed field; all positive (a bright ball)
    auto v = shapes::sample(geometry, [&](const Eigen::Vector3d& p) {
      const double f = shapes::sphere_field(p, centre, 16.0);
      return offset > 0 ? std::max(f, -offset) + offset : f;
    });
    const auto path = brainmatch::testing::scratch_path("picture_ball.nii.gz");
    volume::write_nifti(path, v);
    std::string picture[2], viewer[2];
    for (int t = 0; t < 2; ++t) {
      pipeline::SurfaceOptions o;
      o.quiet = true;
      o.pictures = true;
      o.threads = t + 1;
      o.isovalue.iso = offset;
      const auto r = pipeline::run_surface(path, o);
      picture[t] = r.brain_picture_png;
      viewer[t] = r.viewer_t1_js;
    }
    std::filesystem::remove(path);
    EXPECT_FALSE(picture[0].empty()) << "offset " << offset;
    EXPECT_FALSE(viewer[0].empty()) << "offset " << offset;
    EXPECT_EQ(picture[0], picture[1]) << "offset " << offset;
    EXPECT_EQ(viewer[0], viewer[1]) << "offset " << offset;
  }
}
