// Thickness with known answers: concentric spheres, parallel planes, the triangle's regions.
#include "brainmatch/morphometry/thickness.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "brainmatch/core/error.h"
#include "brainmatch/matching/nearest.h"
#include "brainmatch/testing/shapes.h"

namespace brainmatch::morphometry {
namespace {

using Eigen::Vector3d;

TEST(ClosestPointOnTriangle, EachRegionOfTheTriangle) {
  const Vector3d a(0, 0, 0), b(2, 0, 0), c(0, 2, 0);
  EXPECT_LT((closest_point_on_triangle({0.5, 0.5, 3}, a, b, c) - Vector3d(0.5, 0.5, 0)).norm(), 1e-12);  // face
  EXPECT_LT((closest_point_on_triangle({-1, -1, 1}, a, b, c) - a).norm(), 1e-12);                      // vertex a
  EXPECT_LT((closest_point_on_triangle({3, -1, 0}, a, b, c) - b).norm(), 1e-12);                       // vertex b
  EXPECT_LT((closest_point_on_triangle({1, -1, 0}, a, b, c) - Vector3d(1, 0, 0)).norm(), 1e-12);       // edge ab
  EXPECT_LT((closest_point_on_triangle({2, 2, 0}, a, b, c) - Vector3d(1, 1, 0)).norm(), 1e-12);        // edge bc
  EXPECT_LT((closest_point_on_triangle({-1, 1, 5}, a, b, c) - Vector3d(0, 1, 0)).norm(), 1e-12);       // edge ca
  EXPECT_LT((closest_point_on_triangle({1, 1, 1}, a, a, a) - a).norm(), 1e-12);                        // degenerate
}

// Spheres of radius 20 and 23: 3 mm everywhere, from either side (the flat faces of the
// inner sphere lie slightly inside it: about 0.01 mm at this resolution).
TEST(Thickness, ConcentricSpheresAreThreeMillimetresApart) {
  const mesh::TriangleMesh white = shapes::icosphere(5, 20.0);
  const mesh::TriangleMesh pial = shapes::icosphere(5, 23.0);
  for (const auto& [from, to] : {std::pair{&white, &pial}, std::pair{&pial, &white}}) {
    const std::vector<double> t = cortical_thickness(*from, *to, 2);
    ASSERT_EQ(t.size(), from->vertices.size());
    for (double v : t) EXPECT_NEAR(v, 3.0, 0.03);
  }
}

// The same bytes on one thread as on several.
TEST(Thickness, DoesNotDependOnTheThreadCount) {
  const mesh::TriangleMesh white = shapes::icosphere(4, 20.0);
  mesh::TriangleMesh pial = shapes::icosphere(4, 22.0);
  for (auto& v : pial.vertices) v += Vector3d(0.7, -0.3, 0.2);  // off-centre: thickness 1.3-2.7 mm
  EXPECT_EQ(cortical_thickness(white, pial, 1), cortical_thickness(white, pial, 3));
}

// A pial surface beyond the cap: the thickness is kMaxThicknessMm.
TEST(Thickness, IsCappedAtFiveMillimetres) {
  const std::vector<double> t = cortical_thickness(shapes::icosphere(3, 20.0), shapes::icosphere(3, 30.0), 1);
  EXPECT_DOUBLE_EQ(*std::min_element(t.begin(), t.end()), kMaxThicknessMm);
}

// The closest point lies on a face, not at the nearest vertex: a coarse pial surface (large
// triangles) over a fine white one.
TEST(Thickness, FindsTheClosestPointInsideLargeTriangles) {
  const mesh::TriangleMesh white = shapes::icosphere(5, 20.0);
  const mesh::TriangleMesh pial = shapes::icosphere(2, 24.0);  // edges about 6 mm
  const ClosestPointOnSurface on_pial(pial);
  double worst = 0;
  for (const auto& v : white.vertices) {
    const Vector3d p = on_pial.closest(v);
    // Brute force over every face.
    double best = 1e300;
    for (const auto& f : pial.faces)
      best = std::min(best, (closest_point_on_triangle(v, pial.vertices[f[0]], pial.vertices[f[1]],
                                                       pial.vertices[f[2]]) - v).norm());
    worst = std::max(worst, (p - v).norm() - best);
  }
  EXPECT_LT(worst, 1e-9);
}

// Along a walk (the vertices in order, each search bounded by the previous answer) the closest
// points are those of independent queries, bit for bit.
TEST(Thickness, AWalkFindsTheSameClosestPoints) {
  const mesh::TriangleMesh white = shapes::icosphere(5, 20.0);
  mesh::TriangleMesh pial = shapes::icosphere(4, 22.5);
  for (auto& v : pial.vertices) v += Vector3d(0.4, 0.1, -0.6);
  const ClosestPointOnSurface on_pial(pial);
  ClosestPointOnSurface::Walk walk;
  for (const auto& v : white.vertices) {
    const Vector3d a = on_pial.closest(v), b = on_pial.closest(v, &walk);
    ASSERT_EQ(a, b);
  }
  EXPECT_GE(walk.last_d2, 0.0);
}

// A k-d tree built before and shared gives the same thickness; a tree of other points is
// refused (NearestPoints::holds checks values and order).
TEST(Thickness, ASharedTreeOfTheSameVerticesGivesTheSameThickness) {
  const mesh::TriangleMesh white = shapes::icosphere(4, 20.0);
  mesh::TriangleMesh pial = shapes::icosphere(4, 22.0);
  for (auto& v : pial.vertices) v += Eigen::Vector3d(0.3, -0.2, 0.1);
  const auto tree = std::make_shared<const matching::NearestPoints>(white.vertices);
  EXPECT_TRUE(tree->holds(white.vertices));
  EXPECT_EQ(cortical_thickness(white, pial, 2, tree), cortical_thickness(white, pial, 2));
  mesh::TriangleMesh moved = white;
  moved.vertices[7][0] += 1e-9;
  EXPECT_FALSE(tree->holds(moved.vertices));
  EXPECT_FALSE(tree->holds(pial.vertices));
  EXPECT_THROW(ClosestPointOnSurface(moved, tree), InvalidInputError);
  EXPECT_THROW(cortical_thickness(pial, white, 1, tree), InvalidInputError);
}

// Each face shared by the candidates' fans is tested once: the same point, to the bit, as
// testing every fan in full (the candidate vertices themselves first, as closest() does), for
// 1, 4 and 16 candidates (16 fans hold more faces than the list of those already tested). The
// surface is jittered by up to half an edge, so that the nearest vertex's fan often lacks the
// closest point.
TEST(Thickness, FacesSharedByTheCandidatesAreTestedOnce) {
  mesh::TriangleMesh pial = shapes::icosphere(3, 22.5);  // edges about 2.8 mm
  std::uint32_t state = 12345;
  const auto jitter = [&state] {
    state = state * 1664525u + 1013904223u;
    return (static_cast<double>(state >> 8) / 16777216.0 - 0.5) * 2.8;
  };
  for (auto& v : pial.vertices) v += Vector3d(jitter(), jitter(), jitter());
  const mesh::TriangleMesh white = shapes::icosphere(4, 20.0);
  int beyond_first_fan = 0;
  const matching::NearestPoints tree(pial.vertices);
  for (const int k : {1, 4, 16}) {
    const ClosestPointOnSurface on_pial(pial, k);
    for (const auto& q : white.vertices) {
      Vector3d best = q;
      double best_d2 = std::numeric_limits<double>::infinity();
      bool first = true;
      for (const auto& [v, d2] : tree.nearest(q, k)) {
        const Vector3d before = best;
        if (d2 < best_d2) {
          best_d2 = d2;
          best = pial.vertices[static_cast<std::size_t>(v)];
        }
        for (const auto& f : pial.faces) {
          if (f[0] != v && f[1] != v && f[2] != v) continue;
          const Vector3d p =
              closest_point_on_triangle(q, pial.vertices[f[0]], pial.vertices[f[1]], pial.vertices[f[2]]);
          if ((p - q).squaredNorm() < best_d2) {
            best_d2 = (p - q).squaredNorm();
            best = p;
          }
        }
        if (!first && best != before) ++beyond_first_fan;
        first = false;
      }
      ASSERT_EQ(on_pial.closest(q), best) << k << " candidates";
    }
  }
  EXPECT_GT(beyond_first_fan, 100);  // the later fans matter
}

}  // namespace
}  // namespace brainmatch::morphometry
