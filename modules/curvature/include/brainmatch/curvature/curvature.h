#pragma once
//! \file Discrete curvature and the four surface classes of the paper (section 6, Table 1).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "brainmatch/core/colour.h"
#include "brainmatch/mesh/triangle_mesh.h"

namespace brainmatch::curvature {

//! Table 1 of the paper: sign of the mean-curvature operator x sign of the angle deficit.
enum class SurfaceClass : std::uint8_t {
  kConvexHyperbolic = 1,   //!< green
  kConvexElliptic = 2,     //!< yellow (gyral crowns)
  kConcaveHyperbolic = 3,  //!< blue
  kConcaveElliptic = 4,    //!< red (sulcal minima)
};

//! Name of a class as written in GIFTI label tables ("convex-hyperbolic", ...).
std::string class_name(SurfaceClass c);
//! Table 1 colour of a class.
Rgb class_colour(SurfaceClass c);
inline bool is_concave(SurfaceClass c) {
  return c == SurfaceClass::kConcaveHyperbolic || c == SurfaceClass::kConcaveElliptic;
}
inline bool is_elliptic(SurfaceClass c) {
  return c == SurfaceClass::kConvexElliptic || c == SurfaceClass::kConcaveElliptic;
}

//! Per-vertex curvature of a closed triangle mesh.
struct Curvature {
  //! Unit vertex normals: the incident face normals weighted by the face's angle at the
  //! vertex (Thuermer and Wuethrich), outward for an outward-oriented mesh.
  std::vector<Eigen::Vector3d> normals;
  //! Kdir(x_i) . n_i with Kdir(x_i) = sum_j (cot a_j + cot b_j)(x_j - x_i) (section 6.1).
  std::vector<double> kdir_dot_normal;
  //! 2 pi - sum of the incident angles (section 6.2).
  std::vector<double> angle_deficit;
  //! Meyer et al.'s mixed Voronoi area of each vertex (mm^2); they sum to the surface area.
  std::vector<double> area;
  //! Mean curvature (1/mm), Meyer et al.: -Kdir . n / (4 A_mixed); positive where convex
  //! with outward normals (1/r on a sphere of radius r).
  std::vector<double> mean;
  //! Gaussian curvature (1/mm^2), Meyer et al.: angle deficit / A_mixed (1/r^2 on a sphere).
  std::vector<double> gaussian;
  //! Table 1 class: convex when Kdir . n <= 0 with the outward normal (the paper's inequality
  //! read with outward normals: on a sphere Kdir points inwards), elliptic when the angle
  //! deficit is > 0.
  std::vector<SurfaceClass> classes;
};

//! Computes normals, both operators, Meyer magnitudes and the classes. Degenerate
//! triangles contribute nothing to the cotangent sums (their cotangents are clamped).
Curvature compute_curvature(const mesh::TriangleMesh& mesh);

}  // namespace brainmatch::curvature
