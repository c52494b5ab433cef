#include <gtest/gtest.h>

#include "brainmatch/mesh/triangle_mesh.h"

using namespace brainmatch::mesh;

namespace {

TriangleMesh tetrahedron() {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return m;
}

}  // namespace

TEST(Topology, TetrahedronIsClosedSphere) {
  const auto t = analyze_topology(tetrahedron());
  EXPECT_TRUE(t.is_closed_manifold());
  EXPECT_EQ(t.edges, 6);
  EXPECT_EQ(t.euler_characteristic(), 2);
  EXPECT_EQ(t.genus(), 0);
  EXPECT_NEAR(enclosed_volume(tetrahedron()), 1.0 / 6.0, 1e-12);
  EXPECT_NEAR(surface_area(tetrahedron()), 1.5 + std::sqrt(3.0) / 2.0, 1e-12);
}

TEST(Topology, DetectsBoundaryAndFlippedFace) {
  auto open = tetrahedron();
  open.faces.pop_back();
  EXPECT_EQ(analyze_topology(open).boundary_edges, 3);
  auto flipped = tetrahedron();
  std::swap(flipped.faces[0][1], flipped.faces[0][2]);
  EXPECT_EQ(analyze_topology(flipped).inconsistent_edges, 3);
}

TEST(Topology, DetectsNonManifoldEdgeAndVertex) {
  auto m = tetrahedron();
  m.vertices.push_back({1, 1, 1});
  m.faces.push_back({1, 2, 4});  // third face on edge 1-2
  EXPECT_EQ(analyze_topology(m).non_manifold_edges, 1);
  // Two tetrahedra sharing only vertex 0: a non-manifold vertex.
  TriangleMesh two = tetrahedron();
  const int base = 4;
  two.vertices.push_back({-1, 0, 0});
  two.vertices.push_back({0, -1, 0});
  two.vertices.push_back({0, 0, -1});
  two.faces.push_back({0, base, base + 1});
  two.faces.push_back({0, base + 1, base + 2});
  two.faces.push_back({0, base + 2, base});
  two.faces.push_back({base, base + 2, base + 1});
  EXPECT_EQ(analyze_topology(two).non_manifold_vertices, 1);
}

TEST(Topology, CountEdgesAgreesWithTheFullAnalysis) {
  // Closed, open, a non-manifold edge, a degenerate face and a vertex of no face: the edges and
  // boundary edges of count_edges() are analyze_topology()'s.
  std::vector<TriangleMesh> meshes(5, tetrahedron());
  meshes[1].faces.pop_back();
  meshes[2].vertices.push_back({1, 1, 1});
  meshes[2].faces.push_back({1, 2, 4});
  meshes[3].faces.push_back({0, 0, 1});
  meshes[4].vertices.push_back({5, 5, 5});
  meshes[4].faces.erase(meshes[4].faces.begin());
  const std::vector<std::pair<int, int>> expected = {{6, 0}, {6, 3}, {8, 2}, {6, 0}, {6, 3}};
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const Topology t = analyze_topology(meshes[m]);
    const EdgeCounts c = count_edges(meshes[m]);
    EXPECT_EQ(c.edges, t.edges) << m;
    EXPECT_EQ(c.boundary_edges, t.boundary_edges) << m;
    EXPECT_EQ(std::make_pair(c.edges, c.boundary_edges), expected[m]) << m;
  }
}

TEST(LargestComponent, KeepsMostFacesAndReportsDropped) {
  TriangleMesh m = tetrahedron();
  m.vertices.push_back({5, 5, 5});
  m.vertices.push_back({6, 5, 5});
  m.vertices.push_back({5, 6, 5});
  m.faces.push_back({4, 5, 6});
  ComponentReport r;
  const auto kept = keep_largest_component(m, &r);
  EXPECT_EQ(kept.face_count(), 4);
  EXPECT_EQ(kept.vertex_count(), 4);
  EXPECT_EQ(r.components, 2);
  EXPECT_EQ(r.dropped_components, 1);
  EXPECT_EQ(r.dropped_faces, 1);
  EXPECT_EQ(r.dropped_vertices, 3);
}

TEST(CoarseMajority, EachCoarseVertexTakesItsDescendantsMostFrequentLabel) {
  // fine vertices 0..6 onto coarse 0..3: coarse 0 gets {5, 5, 7}, coarse 1 a tie {7, 5} (the
  // smaller wins), coarse 2 {9}, coarse 3 nothing (0); ancestor -1 and 4 (out of range) skipped
  const std::vector<int> ancestor = {0, 0, 0, 1, 1, 2, -1, 4};
  const std::vector<int> labels = {5, 7, 5, 7, 5, 9, 3, 3};
  EXPECT_EQ(coarse_majority(ancestor, labels, 4), (std::vector<int>{5, 5, 9, 0}));
}
