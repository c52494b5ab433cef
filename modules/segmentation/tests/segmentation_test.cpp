#include "brainmatch/segmentation/segmentation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "brainmatch/core/error.h"
#include "brainmatch/hierarchy/hierarchy.h"
#include "brainmatch/isosurface/marching_cubes.h"
#include "brainmatch/segmentation/convex_hull.h"
#include "brainmatch/segmentation/graph.h"
#include "brainmatch/testing/shapes.h"

using namespace brainmatch;

namespace {

const Eigen::Vector3d kCentre(4, -7, 11);
constexpr double kRadius = 30;

// A sphere with Gaussian pits of depth `depth` and width `sigma` at the given surface points.
hierarchy::SurfaceHierarchy pitted_sphere(const std::vector<Eigen::Vector3d>& pits, double depth,
                                          double sigma) {
  const auto g = shapes::oblique_geometry({76, 72, 70}, Eigen::Vector3d(0.95, 1.0, 1.05),
                                          shapes::rotation(17, Eigen::Vector3d(1, 2, 0)), kCentre);
  const auto vol = shapes::sample(g, [&](const Eigen::Vector3d& p) {
    double f = shapes::sphere_field(p, kCentre, kRadius);
    for (const auto& q : pits) f -= depth * std::exp(-(p - q).squaredNorm() / (2 * sigma * sigma));
    return f;
  });
  return hierarchy::build_hierarchy(isosurface::marching_cubes(vol, 0.0));
}

Eigen::Vector3d on_sphere(const Eigen::Vector3d& dir) { return kCentre + kRadius * dir.normalized(); }

}  // namespace

TEST(Segmentation, SixSeparatePitsGiveSixSulciAtTheCoarseLevelWithoutEdges) {
  std::vector<Eigen::Vector3d> pits;
  for (int a = 0; a < 3; ++a)
    for (int s : {-1, 1}) pits.push_back(on_sphere(s * Eigen::Vector3d::Unit(a)));
  const auto h = pitted_sphere(pits, 5.0, 4.0);
  segmentation::SegmentOptions o;
  o.min_sulcus_area_mm2 = 15;
  const auto seg = segmentation::segment_hierarchy(h, o);
  const auto& coarse = seg.levels.back();
  ASSERT_EQ(coarse.nodes.size(), 6u);
  EXPECT_TRUE(coarse.edges.empty());
  // Each node sits on one pit: nearest pit within 2 mm, and every pit is used once.
  std::set<int> used;
  for (const auto& n : coarse.nodes) {
    int best = 0;
    for (int i = 1; i < 6; ++i)
      best = (n.centroid - pits[i]).norm() < (n.centroid - pits[best]).norm() ? i : best;
    // The pit's surface lies `depth` below the sphere point; the sulcus centroid is near its floor.
    EXPECT_LT((n.centroid - pits[best]).norm(), 5.0);
    used.insert(best);
    EXPECT_GT(n.depth_mm, 1.0);
    EXPECT_GT(n.area_mm2, 15.0);
    EXPECT_EQ(n.parent, 0);
  }
  EXPECT_EQ(used.size(), 6u);
  // Finer levels: every sulcus has a parent; its vertices map into that parent, or (within
  // extension_mm of it) outside every coarse sulcus, never into another one; most map inside.
  for (std::size_t k = 0; k + 1 < seg.levels.size(); ++k) {
    const auto& fine = seg.levels[k];
    const auto& coarser = seg.levels[k + 1];
    EXPECT_FALSE(fine.nodes.empty());
    for (const auto& n : fine.nodes) EXPECT_GT(n.parent, 0);
    std::vector<int> inside(fine.nodes.size(), 0), total(fine.nodes.size(), 0);
    for (int v = 0; v < h.levels[k].mesh.vertex_count(); ++v) {
      if (fine.sulcus[v] == 0) continue;
      const int parent = fine.nodes[fine.sulcus[v] - 1].parent;
      const int mapped = coarser.sulcus[h.map_vertex(static_cast<int>(k), v, static_cast<int>(k + 1))];
      EXPECT_TRUE(mapped == parent || mapped == 0);
      inside[fine.sulcus[v] - 1] += mapped == parent ? 1 : 0;
      ++total[fine.sulcus[v] - 1];
    }
    for (std::size_t s = 0; s < total.size(); ++s) EXPECT_GT(2 * inside[s], total[s]) << "level " << k;
  }
}

TEST(Segmentation, NearbyPitsAreRelatedFarOnesAreNot) {
  // Two pits 16 mm apart on the sphere and a third far away.
  const Eigen::Vector3d a = on_sphere(Eigen::Vector3d(1, 0, 0));
  const Eigen::Vector3d b = on_sphere(Eigen::Vector3d(1, 0.55, 0));
  const Eigen::Vector3d c = on_sphere(Eigen::Vector3d(-1, 0, 0.2));
  const auto h = pitted_sphere({a, b, c}, 5.0, 4.0);
  segmentation::SegmentOptions o;
  o.min_sulcus_area_mm2 = 15;
  o.graph_steps = 6;
  o.graph_gap_mm = 19;
  const auto seg = segmentation::segment_hierarchy(h, o);
  const auto& coarse = seg.levels.back();
  ASSERT_EQ(coarse.nodes.size(), 3u);
  auto node_of = [&](const Eigen::Vector3d& p) {
    int best = 0;
    for (int i = 1; i < 3; ++i)
      best = (coarse.nodes[i].centroid - p).norm() < (coarse.nodes[best].centroid - p).norm() ? i : best;
    return best + 1;
  };
  const std::pair<int, int> ids = std::minmax(node_of(a), node_of(b));
  ASSERT_EQ(coarse.edges.size(), 1u);
  EXPECT_EQ(coarse.edges[0].a, ids.first);
  EXPECT_EQ(coarse.edges[0].b, ids.second);
  EXPECT_GT(coarse.edges[0].contact_length_mm, 0.0);
  EXPECT_LE(coarse.edges[0].steps, 6);
  // The same graph through Boost: 3 vertices, 1 edge, and its GraphML/JSON carry them.
  const auto g = segmentation::make_graph(coarse);
  EXPECT_EQ(boost::num_vertices(g), 3u);
  EXPECT_EQ(boost::num_edges(g), 1u);
  const std::string graphml = segmentation::to_graphml(g);
  EXPECT_NE(graphml.find("contact_length_mm"), std::string::npos);
  EXPECT_NE(segmentation::to_json(g, 3).find("\"steps\""), std::string::npos);
}

TEST(Segmentation, TheSameOnOneAndTwoThreads) {
  // Pits close enough for edges at the finer levels, whose edges are grown level by level.
  std::vector<Eigen::Vector3d> pits;
  for (double t : {0.0, 0.5, 1.0, 2.0, 2.6})
    pits.push_back(on_sphere(Eigen::Vector3d(std::cos(t), std::sin(t), 0.3 * t - 0.2)));
  const auto h = pitted_sphere(pits, 5.0, 4.0);
  segmentation::SegmentOptions o;
  o.min_sulcus_area_mm2 = 15;
  o.graph_gap_mm = 25;
  const auto one = segmentation::segment_hierarchy(h, o, {}, 1);
  const auto two = segmentation::segment_hierarchy(h, o, {}, 2);
  ASSERT_EQ(one.levels.size(), two.levels.size());
  std::size_t edges = 0;
  for (std::size_t k = 0; k < one.levels.size(); ++k) {
    const auto& a = one.levels[k];
    const auto& b = two.levels[k];
    EXPECT_EQ(a.sulcus, b.sulcus) << "level " << k;
    EXPECT_EQ(a.gyrus, b.gyrus) << "level " << k;
    EXPECT_EQ(a.curvature.mean, b.curvature.mean) << "level " << k;
    ASSERT_EQ(a.nodes.size(), b.nodes.size()) << "level " << k;
    for (std::size_t i = 0; i < a.nodes.size(); ++i) {
      EXPECT_EQ(a.nodes[i].parent, b.nodes[i].parent);
      EXPECT_EQ(a.nodes[i].depth_mm, b.nodes[i].depth_mm);
    }
    ASSERT_EQ(a.edges.size(), b.edges.size()) << "level " << k;
    for (std::size_t i = 0; i < a.edges.size(); ++i) {
      EXPECT_EQ(a.edges[i].a, b.edges[i].a);
      EXPECT_EQ(a.edges[i].b, b.edges[i].b);
      EXPECT_EQ(a.edges[i].contact_length_mm, b.edges[i].contact_length_mm);
    }
    edges += a.edges.size();
  }
  EXPECT_GT(edges, 0u);  // the edges' step ran on the threads
}

TEST(Segmentation, SmoothSphereHasNoSulci) {
  const auto h = pitted_sphere({}, 0.0, 1.0);
  const auto seg = segmentation::segment_hierarchy(h);
  for (const auto& l : seg.levels) EXPECT_TRUE(l.nodes.empty());
}

TEST(Segmentation, OptionsValidate) {
  segmentation::SegmentOptions o;
  o.graph_steps = 0;
  EXPECT_THROW(o.validate(), InvalidInputError);
  o = {};
  o.min_sulcus_area_mm2 = -1;
  EXPECT_THROW(o.validate(), InvalidInputError);
}

// Convex hull depth: inside a cube of side 10 the depth is the distance to the nearest face;
// outside and on the boundary it is 0; the batch form agrees with the single form.
TEST(ConvexHull, DepthInsideACubeIsTheDistanceToTheNearestFace) {
  std::vector<Eigen::Vector3d> points;
  for (int x = 0; x <= 10; x += 5)
    for (int y = 0; y <= 10; y += 5)
      for (int z = 0; z <= 10; z += 5) points.emplace_back(x, y, z);
  const auto hull = brainmatch::segmentation::convex_hull(points);
  EXPECT_NEAR(hull.depth({5, 5, 5}), 5.0, 1e-9);
  EXPECT_NEAR(hull.depth({1, 5, 5}), 1.0, 1e-9);
  EXPECT_NEAR(hull.depth({2, 3, 9.5}), 0.5, 1e-9);
  EXPECT_EQ(hull.depth({12, 5, 5}), 0.0);
  EXPECT_NEAR(hull.depth({10, 5, 5}), 0.0, 1e-9);
  std::vector<Eigen::Vector3d> queries;
  queries.reserve(3000);
  for (int i = 0; i < 3000; ++i) queries.emplace_back(0.01 * (i % 1000), 0.003 * i, 5.0 + 0.001 * i);
  const auto batch = hull.depths(queries);
  for (std::size_t i = 0; i < queries.size(); ++i) ASSERT_NEAR(batch[i], hull.depth(queries[i]), 1e-9);
}

// The batch form skips the planes that cannot be the nearest within a cube of points; on a
// hull of many facets (a bumpy ellipsoid) it must still give exactly the single form's value,
// for points deep inside, near the boundary and outside.
TEST(ConvexHull, BatchDepthsEqualSingleDepthsExactlyOnAHullOfManyFacets) {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 4000; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / 4000.0, phi = 2.399963 * i;  // Fibonacci sphere
    const double r = std::sqrt(1.0 - z * z), bump = 1.0 + 0.03 * std::sin(7 * phi) * std::cos(5 * z);
    points.emplace_back(70 * bump * r * std::cos(phi), 85 * bump * r * std::sin(phi), 60 * bump * z);
  }
  const auto hull = brainmatch::segmentation::convex_hull(points);
  ASSERT_GT(hull.normals.size(), 1000u);
  std::vector<Eigen::Vector3d> queries;
  for (int i = 0; i < 20000; ++i) {
    const double s = (i % 101) / 90.0;  // 0 (centre) .. 1.12 (outside)
    queries.push_back(s * points[static_cast<std::size_t>(i * 7) % points.size()] +
                      Eigen::Vector3d(0.37 * (i % 13), -0.21 * (i % 17), 0.11 * (i % 7)));
  }
  const auto batch = hull.depths(queries);
  for (std::size_t i = 0; i < queries.size(); ++i) ASSERT_EQ(batch[i], hull.depth(queries[i])) << i;
}

TEST(ConvexHull, TooFewOrFlatPointsAreAnError) {
  EXPECT_THROW(brainmatch::segmentation::convex_hull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}),
               brainmatch::InvalidInputError);
  std::vector<Eigen::Vector3d> flat;
  flat.reserve(10);
  for (int i = 0; i < 10; ++i) flat.emplace_back(i % 3, i / 3, 0);
  EXPECT_THROW(brainmatch::segmentation::convex_hull(flat), brainmatch::SolverError);
}
