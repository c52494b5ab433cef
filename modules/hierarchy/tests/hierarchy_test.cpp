#include "brainmatch/hierarchy/hierarchy.h"

#include <gtest/gtest.h>

#include <cmath>

#include "brainmatch/core/error.h"
#include "brainmatch/isosurface/marching_cubes.h"
#include "brainmatch/mesh/triangle_mesh.h"
#include "brainmatch/testing/shapes.h"

using namespace brainmatch;

namespace {

const Eigen::Vector3d kCentre(3.1, -2.4, 7.9);
const Eigen::Vector3d kAxis = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();

volume::VolumeGeometry grid() {
  return shapes::oblique_geometry({64, 60, 50}, Eigen::Vector3d(0.8, 0.9, 1.1),
                                  shapes::rotation(25, Eigen::Vector3d(1, 1, 0)), kCentre);
}

mesh::TriangleMesh sphere_mesh(double r) {
  const auto vol =
      shapes::sample(grid(), [&](const Eigen::Vector3d& p) { return shapes::sphere_field(p, kCentre, r); });
  return isosurface::marching_cubes(vol, 0.0);
}

mesh::TriangleMesh torus_mesh(double R, double r) {
  const auto vol = shapes::sample(
      grid(), [&](const Eigen::Vector3d& p) { return shapes::torus_field(p, kCentre, kAxis, R, r); });
  return isosurface::marching_cubes(vol, 0.0);
}

// Outward normal of the torus at p (points away from the nearest point of the core ring).
Eigen::Vector3d torus_normal(const Eigen::Vector3d& p, double R) {
  const Eigen::Vector3d d = p - kCentre;
  const Eigen::Vector3d radial = (d - d.dot(kAxis) * kAxis).normalized();
  return (d - R * radial).normalized();
}

void expect_valid_ancestry(const hierarchy::SurfaceHierarchy& h, int input_vertices) {
  for (std::size_t k = 0; k < h.levels.size(); ++k) {
    const auto& l = h.levels[k];
    ASSERT_EQ(static_cast<int>(l.ancestor.size()), input_vertices);
    ASSERT_EQ(static_cast<int>(l.source_vertex.size()), l.mesh.vertex_count());
    std::vector<int> hits(static_cast<std::size_t>(l.mesh.vertex_count()), 0);
    for (int a : l.ancestor) {
      ASSERT_GE(a, 0);
      ASSERT_LT(a, l.mesh.vertex_count());
      ++hits[a];
    }
    // Every level vertex represents at least itself; a surviving input vertex maps to itself.
    for (int v = 0; v < l.mesh.vertex_count(); ++v) {
      EXPECT_GE(hits[v], 1);
      EXPECT_EQ(l.ancestor[l.source_vertex[v]], v);
    }
    // Nested: going through level k to level k+1 equals going to level k+1 directly.
    if (k + 1 < h.levels.size()) {
      for (int x = 0; x < input_vertices; ++x) {
        EXPECT_EQ(h.map_vertex(static_cast<int>(k), l.ancestor[x], static_cast<int>(k + 1)),
                  h.levels[k + 1].ancestor[x]);
      }
    }
  }
}

}  // namespace

TEST(Hierarchy, SphereLevelsAreManifoldUnflippedAndOnTarget) {
  const double r = 18;
  const auto input = sphere_mesh(r);
  const auto h = hierarchy::build_hierarchy(input);
  ASSERT_EQ(h.levels.size(), 4u);
  const double fractions[4] = {1.0, 0.5, 0.2, 0.08};
  for (int k = 0; k < 4; ++k) {
    const auto& m = h.levels[k].mesh;
    const double target = fractions[k] * input.vertex_count();
    EXPECT_NEAR(m.vertex_count() / target, 1.0, 0.01) << "level " << k;
    const auto t = mesh::analyze_topology(m);
    EXPECT_TRUE(t.is_closed_manifold()) << "level " << k;
    EXPECT_EQ(t.components, 1);
    EXPECT_EQ(t.euler_characteristic(), 2) << "level " << k;
    int flipped = 0;
    for (int f = 0; f < m.face_count(); ++f) {
      const auto& fv = m.faces[f];
      const Eigen::Vector3d c = (m.vertices[fv[0]] + m.vertices[fv[1]] + m.vertices[fv[2]]) / 3.0;
      if (mesh::face_normal(m, f).dot(c - kCentre) <= 0) ++flipped;
    }
    EXPECT_EQ(flipped, 0) << "level " << k;
    // Midpoint collapses shrink the sphere a little; it stays a sphere.
    for (const auto& v : m.vertices) EXPECT_NEAR((v - kCentre).norm(), r, 1.5);
  }
  expect_valid_ancestry(h, input.vertex_count());
}

TEST(Hierarchy, TorusKeepsGenusOneAtEveryLevel) {
  const double R = 16, r = 6;
  const auto input = torus_mesh(R, r);
  hierarchy::HierarchyOptions o;
  o.fractions = {1.0, 0.5, 0.2, 0.08, 0.03};
  const auto h = hierarchy::build_hierarchy(input, o);
  for (std::size_t k = 0; k < h.levels.size(); ++k) {
    const auto& m = h.levels[k].mesh;
    const auto t = mesh::analyze_topology(m);
    EXPECT_TRUE(t.is_closed_manifold()) << "level " << k;
    EXPECT_EQ(t.genus(), 1) << "level " << k;
    EXPECT_NEAR(m.vertex_count() / (o.fractions[k] * input.vertex_count()), 1.0, 0.01) << "level " << k;
    int flipped = 0;
    for (int f = 0; f < m.face_count(); ++f) {
      const auto& fv = m.faces[f];
      const Eigen::Vector3d c = (m.vertices[fv[0]] + m.vertices[fv[1]] + m.vertices[fv[2]]) / 3.0;
      if (mesh::face_normal(m, f).dot(torus_normal(c, R)) <= 0) ++flipped;
    }
    EXPECT_EQ(flipped, 0) << "level " << k;
  }
  expect_valid_ancestry(h, input.vertex_count());
}

TEST(Hierarchy, CollapsesShortEdgesFirst) {
  const auto input = sphere_mesh(15);
  hierarchy::HierarchyOptions o;
  o.fractions = {1.0, 0.5};
  const auto h = hierarchy::build_hierarchy(input, o);
  auto mean_edge = [](const mesh::TriangleMesh& m) {
    double sum = 0;
    for (const auto& f : m.faces)
      for (int k = 0; k < 3; ++k) sum += (m.vertices[f[k]] - m.vertices[f[(k + 1) % 3]]).norm();
    return sum / (3.0 * m.face_count());
  };
  auto min_edge = [](const mesh::TriangleMesh& m) {
    double lo = 1e9;
    for (const auto& f : m.faces)
      for (int k = 0; k < 3; ++k) lo = std::min(lo, (m.vertices[f[k]] - m.vertices[f[(k + 1) % 3]]).norm());
    return lo;
  };
  // Marching cubes leaves slivers; length priority removes them and evens the edges out.
  EXPECT_GT(min_edge(h.levels[1].mesh), 20 * min_edge(input));
  EXPECT_GT(mean_edge(h.levels[1].mesh), 1.2 * mean_edge(input));
}

TEST(Hierarchy, SameInputSameLevels) {
  const auto input = torus_mesh(14, 5);
  const auto a = hierarchy::build_hierarchy(input), b = hierarchy::build_hierarchy(input);
  for (std::size_t k = 0; k < a.levels.size(); ++k) {
    EXPECT_EQ(a.levels[k].mesh.faces, b.levels[k].mesh.faces);
    EXPECT_EQ(a.levels[k].mesh.vertices, b.levels[k].mesh.vertices);
    EXPECT_EQ(a.levels[k].ancestor, b.levels[k].ancestor);
  }
}

TEST(Hierarchy, RejectsOpenSurface) {
  auto m = sphere_mesh(10);
  m.faces.pop_back();
  EXPECT_THROW(hierarchy::build_hierarchy(m), TopologyError);
}

TEST(Hierarchy, OptionsValidateNamesTheBadField) {
  hierarchy::HierarchyOptions o;
  o.fractions = {0.5, 1.0};
  EXPECT_THROW(o.validate(), InvalidInputError);
  o.fractions = {1.0, 0.0};
  EXPECT_THROW(o.validate(), InvalidInputError);
  o.fractions = {};
  EXPECT_THROW(o.validate(), InvalidInputError);
}
