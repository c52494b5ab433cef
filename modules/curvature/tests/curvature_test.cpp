#include "brainmatch/curvature/curvature.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "brainmatch/hierarchy/hierarchy.h"
#include "brainmatch/isosurface/marching_cubes.h"
#include "brainmatch/testing/shapes.h"

using namespace brainmatch;
using curvature::SurfaceClass;

namespace {

using shapes::icosphere;

// A grid over (u, v) in [0, 2pi)^2, periodic in both: a torus of ring radius R, tube r.
mesh::TriangleMesh torus(double R, double r, int nu, int nv) {
  mesh::TriangleMesh m;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      m.vertices.emplace_back((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u),
                              r * std::sin(v));
    }
  auto id = [&](int i, int j) { return ((i + nu) % nu) * nv + (j + nv) % nv; };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

// Surface of revolution about z: radius R0 (1 - g exp(-((phi - pi/2) / w)^2)) at polar
// angle phi: a sphere with a groove around its equator.
mesh::TriangleMesh grooved_sphere(double R0, double g, double w, int nphi, int ntheta,
                                  std::vector<double>* phis) {
  mesh::TriangleMesh m;
  auto radius = [&](double phi) { return R0 * (1 - g * std::exp(-std::pow((phi - M_PI / 2) / w, 2))); };
  m.vertices.emplace_back(0, 0, radius(0));
  phis->push_back(0);
  for (int i = 1; i < nphi; ++i) {
    const double phi = M_PI * i / nphi;
    for (int j = 0; j < ntheta; ++j) {
      const double th = 2 * M_PI * j / ntheta, rr = radius(phi);
      m.vertices.emplace_back(rr * std::sin(phi) * std::cos(th), rr * std::sin(phi) * std::sin(th),
                              rr * std::cos(phi));
      phis->push_back(phi);
    }
  }
  m.vertices.emplace_back(0, 0, -radius(M_PI));
  phis->push_back(M_PI);
  const int south = m.vertex_count() - 1;
  auto id = [&](int ring, int j) { return 1 + (ring - 1) * ntheta + (j + ntheta) % ntheta; };
  for (int j = 0; j < ntheta; ++j) m.faces.push_back({0, id(1, j), id(1, j + 1)});
  for (int ring = 1; ring + 1 < nphi; ++ring)
    for (int j = 0; j < ntheta; ++j) {
      m.faces.push_back({id(ring, j), id(ring + 1, j), id(ring + 1, j + 1)});
      m.faces.push_back({id(ring, j), id(ring + 1, j + 1), id(ring, j + 1)});
    }
  for (int j = 0; j < ntheta; ++j) m.faces.push_back({south, id(nphi - 1, j + 1), id(nphi - 1, j)});
  return m;
}

}  // namespace

TEST(Curvature, FineSphereMagnitudesWithinOnePercent) {
  const double r = 12.5;
  const auto m = icosphere(5, r);  // 10242 vertices
  const auto c = curvature::compute_curvature(m);
  double area = 0;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    EXPECT_NEAR(c.mean[i] * r, 1.0, 0.01);
    EXPECT_NEAR(c.gaussian[i] * r * r, 1.0, 0.01);
    EXPECT_NEAR(c.normals[i].dot(m.vertices[i].normalized()), 1.0, 1e-6);
    EXPECT_EQ(c.classes[i], SurfaceClass::kConvexElliptic);
    area += c.area[i];
  }
  EXPECT_NEAR(area, mesh::surface_area(m), 1e-6 * area);
}

TEST(Curvature, TorusOuterRingEllipticInnerRingHyperbolicMagnitudesWithinTolerance) {
  const double R = 20, r = 7;
  const int nu = 240, nv = 90;
  const auto m = torus(R, r, nu, nv);
  const auto c = curvature::compute_curvature(m);
  double worst_h = 0, worst_k = 0;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const int v = i * nv + j;
      const double cv = std::cos(2 * M_PI * j / nv);
      const double h = (R + 2 * r * cv) / (2 * r * (R + r * cv));
      const double k = cv / (r * (R + r * cv));
      worst_h = std::max(worst_h, std::abs(c.mean[v] - h));
      worst_k = std::max(worst_k, std::abs(c.gaussian[v] - k));
      if (cv > 0.1) {
        EXPECT_TRUE(curvature::is_elliptic(c.classes[v])) << "outer vertex " << v;
      }
      if (cv < -0.1) {
        EXPECT_FALSE(curvature::is_elliptic(c.classes[v])) << "inner vertex " << v;
      }
      EXPECT_FALSE(curvature::is_concave(c.classes[v]));  // mean curvature > 0 everywhere here
    }
  // Max |H| = 1/r * (R+2r)/(2(R+r)); max |K| = 1/(r (R - r)). Tolerances: 2 % of those.
  EXPECT_LT(worst_h, 0.02 / r);
  EXPECT_LT(worst_k, 0.02 / (r * (R - r)));
}

TEST(Curvature, GrooveOfSurfaceOfRevolutionIsConcave) {
  std::vector<double> phis;
  const double w = 0.12;
  const auto m = grooved_sphere(20, 0.15, w, 240, 240, &phis);
  ASSERT_TRUE(mesh::analyze_topology(m).is_closed_manifold());
  const auto c = curvature::compute_curvature(m);
  int in_groove = 0, outside = 0;
  for (int v = 0; v < m.vertex_count(); ++v) {
    const double d = std::abs(phis[v] - M_PI / 2);
    if (d < w / 3) {
      ++in_groove;
      EXPECT_TRUE(curvature::is_concave(c.classes[v])) << "groove vertex " << v;
    } else if (d > 3 * w) {
      ++outside;
      EXPECT_FALSE(curvature::is_concave(c.classes[v])) << "vertex " << v;
    }
  }
  EXPECT_GT(in_groove, 1000);
  EXPECT_GT(outside, 1000);
}

// Marching-cubes spheres are rough at the finest level (sliver triangles); the hierarchy
// evens them out. The stated fractions are measured bounds with margin.
TEST(Curvature, MarchingCubesSphereIsConvexEllipticAlmostEverywhere) {
  const Eigen::Vector3d centre(1, 2, 3);
  const auto g = shapes::oblique_geometry({70, 64, 60}, Eigen::Vector3d(0.9, 1.0, 1.1),
                                          shapes::rotation(20, Eigen::Vector3d(1, 0, 1)), centre);
  const auto vol =
      shapes::sample(g, [&](const Eigen::Vector3d& p) { return shapes::sphere_field(p, centre, 25); });
  const auto h = hierarchy::build_hierarchy(isosurface::marching_cubes(vol, 0.0));
  const double min_fraction[4] = {0.98, 0.995, 0.995, 0.995};
  for (int k = 0; k < 4; ++k) {
    const auto c = curvature::compute_curvature(h.levels[k].mesh);
    int good = 0, concave = 0;
    for (auto cls : c.classes) {
      good += cls == SurfaceClass::kConvexElliptic ? 1 : 0;
      concave += curvature::is_concave(cls) ? 1 : 0;
    }
    const double n = static_cast<double>(c.classes.size());
    EXPECT_GT(good / n, min_fraction[k]) << "level " << k;
    EXPECT_LT(concave / n, 0.01) << "level " << k;
    std::printf("level %d: %.2f %% convex-elliptic, %.2f %% concave\n", k, 100 * good / n, 100 * concave / n);
  }
}
