// Splitting whole-brain surfaces whose hemispheres are known.
#include <gtest/gtest.h>

#include <cmath>

#include "brainmatch/core/error.h"
#include "brainmatch/hemisphere/hemisphere.h"
#include "brainmatch/isosurface/marching_cubes.h"
#include "brainmatch/testing/shapes.h"

namespace brainmatch::hemisphere {
namespace {

using Eigen::Vector3d;

// The fissure between the two hemispheres of the test brain: the surface x = bump(y, z), which
// bulges 5 mm to the right around (y, z) = (0, 15), so that the left hemisphere's medial
// surface crosses the plane x = 0 there.
double bump(double y, double z) { return 5.0 * std::exp(-(y * y + (z - 15) * (z - 15)) / (2 * 12.0 * 12.0)); }

constexpr double kFissureHalfWidth = 3.0, kFissureFloor = -8.0;

// An ellipsoid split down to z = -8 by a 6 mm fissure along x = bump(y, z); below, a bridge.
mesh::TriangleMesh two_hemispheres() {
  const auto geometry = shapes::oblique_geometry({80, 95, 75}, Vector3d(1.5, 1.5, 1.5),
                                                 shapes::rotation(10, Vector3d(1, 1, 0).normalized()), Vector3d::Zero());
  const auto v = shapes::sample(geometry, [](const Vector3d& p) {
    const double e = 40.0 * (1.0 - p.cwiseQuotient(Vector3d(50, 60, 45)).norm());
    const double fissure = std::hypot(p.x() - bump(p.y(), p.z()), std::max(0.0, kFissureFloor - p.z())) - kFissureHalfWidth;
    return std::min(e, fissure);
  });
  return isosurface::marching_cubes(v, 0.0);
}

std::vector<double> vertex_areas(const mesh::TriangleMesh& m) {
  std::vector<double> a(m.vertices.size(), 0.0);
  for (const auto& f : m.faces) {
    const double t = 0.5 * (m.vertices[f[1]] - m.vertices[f[0]]).cross(m.vertices[f[2]] - m.vertices[f[0]]).norm();
    for (int v : f) a[v] += t / 3;
  }
  return a;
}

void expect_open_manifold(const mesh::TriangleMesh& m) {
  const mesh::Topology t = mesh::analyze_topology(m);
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.non_manifold_edges, 0);
  EXPECT_EQ(t.non_manifold_vertices, 0);
  EXPECT_EQ(t.inconsistent_edges, 0);
  EXPECT_GT(t.boundary_edges, 0);
}

TEST(HemisphereSplit, HalvesOfASphereAreDiscsOnTheirSides) {
  const mesh::TriangleMesh sphere = shapes::icosphere(5, 50);
  Plane plane;
  plane.offset = 4.0;
  const HemisphereSplit s = split_hemispheres(sphere, plane);
  for (const HemisphereSurface* h : {&s.left, &s.right}) {
    expect_open_manifold(h->mesh);
    EXPECT_EQ(h->mesh.vertex_count() - mesh::analyze_topology(h->mesh).edges + h->mesh.face_count(), 1);  // a disc
    ASSERT_EQ(h->source_vertex.size(), h->mesh.vertices.size());
    for (std::size_t v = 0; v < h->source_vertex.size(); ++v) {
      EXPECT_EQ(h->mesh.vertices[v], sphere.vertices[h->source_vertex[v]]);
      if (v > 0) {
        EXPECT_LT(h->source_vertex[v - 1], h->source_vertex[v]);  // order kept
      }
    }
  }
  for (const auto& p : s.left.mesh.vertices) EXPECT_LT(p.x(), 4.0);
  for (const auto& p : s.right.mesh.vertices) EXPECT_GE(p.x(), 4.0);
  EXPECT_EQ(s.dropped_vertices, 0);
  EXPECT_EQ(s.reassigned_components, 0);
  EXPECT_GT(s.cut_faces, 0);
}

TEST(HemisphereSplit, GivesTheBulgeAcrossThePlaneBackToItsHemisphere) {
  const mesh::TriangleMesh brain = two_hemispheres();
  ASSERT_EQ(mesh::analyze_topology(brain).components, 1);
  const HemisphereSplit s = split_hemispheres(brain, Plane{});
  EXPECT_GE(s.reassigned_components, 1);
  expect_open_manifold(s.left.mesh);
  expect_open_manifold(s.right.mesh);
  // Above the bridge every vertex is on its side of the fissure, not of the plane.
  int crossing = 0, wrong = 0;
  for (const auto& p : s.left.mesh.vertices) {
    if (p.z() < kFissureFloor + 3) continue;
    if (p.x() > 0) ++crossing;
    if (p.x() > bump(p.y(), p.z())) ++wrong;
  }
  for (const auto& p : s.right.mesh.vertices)
    if (p.z() >= kFissureFloor + 3 && p.x() < bump(p.y(), p.z())) ++wrong;
  EXPECT_GT(crossing, 20);  // the bulge is there, on the left hemisphere
  EXPECT_EQ(wrong, 0);
  // Nothing but the cut is lost.
  EXPECT_LT(s.dropped_vertices, brain.vertex_count() / 50);
}

TEST(HemisphereSplit, DropsTheVerticesNotKept) {
  const mesh::TriangleMesh sphere = shapes::icosphere(4, 50);
  std::vector<char> keep(sphere.vertices.size(), 1);
  for (std::size_t v = 0; v < keep.size(); ++v)
    if (sphere.vertices[v].z() < -30) keep[v] = 0;
  const HemisphereSplit s = split_hemispheres(sphere, Plane{}, keep);
  for (const HemisphereSurface* h : {&s.left, &s.right}) {
    expect_open_manifold(h->mesh);
    for (const auto& p : h->mesh.vertices) EXPECT_GE(p.z(), -30);
  }
}

TEST(HemisphereSplit, AnAdjacencyBuiltBeforeGivesTheSameSplit) {
  const mesh::TriangleMesh brain = two_hemispheres();
  const mesh::VertexAdjacency adjacency = mesh::build_adjacency(brain);
  std::vector<char> keep(brain.vertices.size(), 1);
  for (std::size_t v = 0; v < keep.size(); ++v)
    if (brain.vertices[v].z() < -30) keep[v] = 0;
  for (const auto& k : {std::vector<char>{}, keep}) {
    const HemisphereSplit a = split_hemispheres(brain, Plane{}, k);
    const HemisphereSplit b = split_hemispheres(brain, Plane{}, k, &adjacency);
    EXPECT_EQ(a.left.source_vertex, b.left.source_vertex);
    EXPECT_EQ(a.right.source_vertex, b.right.source_vertex);
    EXPECT_EQ(a.left.mesh.faces, b.left.mesh.faces);
    EXPECT_EQ(a.right.mesh.faces, b.right.mesh.faces);
    EXPECT_EQ(a.reassigned_components, b.reassigned_components);
    EXPECT_GE(b.reassigned_components, 1);  // the bulge's piece went back through the adjacency
  }
  const auto area = vertex_areas(brain);
  std::vector<int> labels(brain.vertices.size(), 3);
  for (std::size_t v = 0; v < labels.size(); ++v)
    if (brain.vertices[v].z() < -25) labels[v] = 7;
  const std::vector<std::string> names = {"Precentral_L", "Cerebelum_Crus1_L"};
  const CortexMask m = cortex_mask(brain, labels, area, names, {3, 7}, 300.0, &adjacency);
  EXPECT_EQ(m.keep, cortex_mask(brain, labels, area, names, {3, 7}).keep);
  EXPECT_GT(m.dropped_area_mm2, 300.0);
  // One of another mesh is refused.
  const mesh::VertexAdjacency other = mesh::build_adjacency(shapes::icosphere(3, 50));
  EXPECT_THROW(split_hemispheres(brain, Plane{}, {}, &other), InvalidInputError);
  EXPECT_THROW(cortex_mask(brain, labels, area, names, {3, 7}, 300.0, &other), InvalidInputError);
}

TEST(CortexMask, DropsLargeNonCorticalRegionsOnly) {
  const mesh::TriangleMesh sphere = shapes::icosphere(5, 50);
  const auto area = vertex_areas(sphere);
  std::vector<int> labels(sphere.vertices.size(), 3);
  for (std::size_t v = 0; v < labels.size(); ++v) {
    const Vector3d& p = sphere.vertices[v];
    if (p.z() < -30) labels[v] = 7;                                   // cap of ~6300 mm²
    if ((p - Vector3d(50, 0, 0)).norm() < 6) labels[v] = 9;           // patch of ~110 mm²
    if ((p - Vector3d(-50, 0, 0)).norm() < 5) labels[v] = 0;          // a small hole in the labels
  }
  const CortexMask m = cortex_mask(sphere, labels, area, {"Precentral_L", "Cerebelum_Crus1_L", "Vermis_1_2"}, {3, 7, 9});
  EXPECT_TRUE(m.unlabelled_dropped);
  double cap = 0;
  for (std::size_t v = 0; v < labels.size(); ++v) {
    EXPECT_EQ(m.keep[v], labels[v] == 7 ? 0 : 1) << v;
    if (labels[v] == 7) cap += area[v];
  }
  EXPECT_NEAR(m.dropped_area_mm2, cap, 1e-6);
  EXPECT_NEAR(cap, 2 * 3.14159265 * 50 * 20, 400);
}

TEST(CortexMask, KeepsUnlabelledVerticesOfASparseLabelSet) {
  const mesh::TriangleMesh sphere = shapes::icosphere(4, 50);
  std::vector<int> labels(sphere.vertices.size(), 0);
  for (std::size_t v = 0; v < labels.size(); ++v)
    if (sphere.vertices[v].z() > 35) labels[v] = 1;
  const CortexMask m = cortex_mask(sphere, labels, vertex_areas(sphere), {"sulcus-1"}, {1});
  EXPECT_FALSE(m.unlabelled_dropped);
  EXPECT_LT(m.labelled_area_share, 0.5);
  for (char k : m.keep) EXPECT_EQ(k, 1);
}

TEST(CortexMask, KnowsTheNonCorticalNames) {
  for (const char* n : {"Cerebelum_3_L", "Vermis_10", "Left-Cerebellum-Cortex", "Brain-Stem", "brainstem", "Thalamus_L",
                        "Caudate_R", "Putamen_L", "Pallidum_R", "Amygdala_L", "Left-Accumbens-area"})
    EXPECT_TRUE(is_non_cortical_name(n)) << n;
  for (const char* n : {"Precentral_L", "ctx-lh-superiorfrontal", "Cingulum_Ant_R", "Hippocampus_L", "ParaHippocampal_R",
                        "ctx-rh-parahippocampal"})
    EXPECT_FALSE(is_non_cortical_name(n)) << n;
}

}  // namespace
}  // namespace brainmatch::hemisphere
