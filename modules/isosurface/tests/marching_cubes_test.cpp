#include "brainmatch/isosurface/marching_cubes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "brainmatch/mesh/triangle_mesh.h"
#include "brainmatch/testing/shapes.h"

using namespace brainmatch;
using shapes::oblique_geometry;
using shapes::rotation;

namespace {

// Anisotropic voxels (0.9 x 1.3 x 1.7 mm) on a grid rotated 30 degrees about an oblique axis.
volume::VolumeGeometry oblique_grid(bool mirrored) {
  Eigen::Matrix3d r = rotation(30, Eigen::Vector3d(1, 2, 3));
  if (mirrored) r.col(0) = -r.col(0);  // negative determinant, like LAS/ASL orientations
  return oblique_geometry({48, 36, 30}, Eigen::Vector3d(0.9, 1.3, 1.7), r, Eigen::Vector3d(10, -20, 5));
}

const Eigen::Vector3d kCentre(10.3, -19.6, 5.2);

}  // namespace

class SphereOnObliqueGrid : public ::testing::TestWithParam<bool> {};

TEST_P(SphereOnObliqueGrid, AreaVolumeAndPositionsMatchTheSphere) {
  const double r = 15.0;
  const auto g = oblique_grid(GetParam());
  const auto vol =
      shapes::sample(g, [&](const Eigen::Vector3d& p) { return shapes::sphere_field(p, kCentre, r); });
  const mesh::TriangleMesh m = isosurface::marching_cubes(vol, 0.0);
  ASSERT_GT(m.face_count(), 1000);
  EXPECT_NEAR(mesh::surface_area(m) / (4 * M_PI * r * r), 1.0, 0.01);
  EXPECT_NEAR(mesh::enclosed_volume(m) / (4.0 / 3.0 * M_PI * r * r * r), 1.0, 0.01);  // positive: outward
  const double half_voxel = 0.5 * g.spacing().minCoeff();
  double worst = 0;
  for (const auto& v : m.vertices) worst = std::max(worst, std::abs((v - kCentre).norm() - r));
  EXPECT_LT(worst, half_voxel);
  const auto t = mesh::analyze_topology(m);
  EXPECT_TRUE(t.is_closed_manifold());
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.euler_characteristic(), 2);
}

INSTANTIATE_TEST_SUITE_P(Handedness, SphereOnObliqueGrid, ::testing::Values(false, true));

TEST(MarchingCubes, FaceNormalsPointOutOfTheBrightObject) {
  const auto g = oblique_grid(true);
  const auto vol =
      shapes::sample(g, [&](const Eigen::Vector3d& p) { return shapes::sphere_field(p, kCentre, 12); });
  const mesh::TriangleMesh m = isosurface::marching_cubes(vol, 0.0);
  int inward = 0;
  for (int f = 0; f < m.face_count(); ++f) {
    const auto& t = m.faces[f];
    const Eigen::Vector3d c = (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3.0;
    if (mesh::face_normal(m, f).dot(c - kCentre) <= 0) ++inward;
  }
  EXPECT_EQ(inward, 0);
}

TEST(MarchingCubes, TorusIsClosedManifoldOfGenusOne) {
  const auto g = oblique_grid(false);
  const auto vol = shapes::sample(g, [&](const Eigen::Vector3d& p) {
    return shapes::torus_field(p, kCentre, Eigen::Vector3d(0.2, 0.3, 1), 12, 4.5);
  });
  const auto t = mesh::analyze_topology(isosurface::marching_cubes(vol, 0.0));
  EXPECT_TRUE(t.is_closed_manifold());
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.euler_characteristic(), 0);
  EXPECT_EQ(t.genus(), 1);
}

// Random voxels exercise every cell configuration, the ambiguous ones included: the surface
// must still be a closed, consistently oriented manifold (neighbouring cells agree on faces).
TEST(MarchingCubes, RandomFieldGivesClosedManifoldWithAmbiguousCells) {
  volume::Volume v;
  v.geometry.size = {24, 20, 18};
  v.voxels.resize(v.geometry.voxel_count());
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int k = 0; k < 18; ++k)
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 24; ++i) {
        const bool border = i == 0 || j == 0 || k == 0 || i == 23 || j == 19 || k == 17;
        v.at(i, j, k) = border ? -1.0f : u(rng);  // closed: the border is outside
      }
  const auto t = mesh::analyze_topology(isosurface::marching_cubes(v, 0.0));
  EXPECT_GT(t.faces, 10000);
  EXPECT_EQ(t.boundary_edges, 0);
  EXPECT_EQ(t.non_manifold_edges, 0);
  EXPECT_EQ(t.non_manifold_vertices, 0);
  EXPECT_EQ(t.inconsistent_edges, 0);
  EXPECT_EQ(t.degenerate_faces, 0);
}

TEST(MarchingCubes, TwoBlobsLargestComponentIsTheBiggerSphere) {
  volume::VolumeGeometry g = oblique_grid(false);
  const Eigen::Vector3d a = kCentre + Eigen::Vector3d(-9, 0, 0), b = kCentre + Eigen::Vector3d(12, 0, 0);
  const auto vol = shapes::sample(g, [&](const Eigen::Vector3d& p) {
    return std::max(shapes::sphere_field(p, a, 8.0), shapes::sphere_field(p, b, 5.0));
  });
  const mesh::TriangleMesh all = isosurface::marching_cubes(vol, 0.0);
  mesh::ComponentReport report;
  const mesh::TriangleMesh big = mesh::keep_largest_component(all, &report);
  EXPECT_EQ(report.components, 2);
  EXPECT_EQ(report.dropped_components, 1);
  EXPECT_EQ(report.dropped_faces, all.face_count() - big.face_count());
  EXPECT_GT(report.dropped_faces, 0);
  for (const auto& v : big.vertices) EXPECT_LT((v - a).norm(), 9.0);
  EXPECT_NEAR(mesh::surface_area(big) / (4 * M_PI * 64), 1.0, 0.02);
}

TEST(MarchingCubes, SameInputSameOutput) {
  const auto g = oblique_grid(false);
  const auto vol =
      shapes::sample(g, [&](const Eigen::Vector3d& p) { return shapes::sphere_field(p, kCentre, 10); });
  const auto m1 = isosurface::marching_cubes(vol, 0.0), m2 = isosurface::marching_cubes(vol, 0.0);
  ASSERT_EQ(m1.vertex_count(), m2.vertex_count());
  EXPECT_EQ(m1.faces, m2.faces);
  EXPECT_EQ(m1.vertices, m2.vertices);
}

TEST(MarchingCubes, SameOutputForOneAndSeveralThreads) {
  // 60 slabs: several fixed chunks, stitched in order whatever the thread count.
  volume::VolumeGeometry g = shapes::oblique_geometry(
      {40, 44, 61}, Eigen::Vector3d(1, 1, 0.8), shapes::rotation(10, Eigen::Vector3d(0, 1, 1)), kCentre);
  const auto vol = shapes::sample(g, [&](const Eigen::Vector3d& p) {
    return shapes::torus_field(p, kCentre, Eigen::Vector3d(1, 0, 1), 11, 4) + 0.3 * std::sin(p[0] * 1.7);
  });
  const auto one = isosurface::marching_cubes(vol, 0.0, 1);
  for (int threads : {2, 3, 8}) {
    const auto many = isosurface::marching_cubes(vol, 0.0, threads);
    EXPECT_EQ(one.faces, many.faces) << threads;
    EXPECT_EQ(one.vertices, many.vertices) << threads;
  }
  EXPECT_EQ(mesh::analyze_topology(one).boundary_edges, 0);
  EXPECT_EQ(mesh::analyze_topology(one).non_manifold_edges, 0);
}
