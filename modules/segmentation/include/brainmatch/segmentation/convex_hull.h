#pragma once
//! \file Convex hull of a point set (Qhull) and the depth of points below it: the sulcal
//! depth measure of the nodes and of the passes between sulci.
#include <Eigen/Core>
#include <vector>

namespace brainmatch::segmentation {

//! The convex hull as facet planes: n . x + offset = 0, n the outward unit normal.
struct ConvexHull {
  std::vector<Eigen::Vector3d> normals;
  std::vector<double> offsets;

  //! Distance (mm) from p to the hull boundary when p lies inside (min over facet planes
  //! of -(n . p + offset)); 0 on or outside the hull.
  double depth(const Eigen::Vector3d& p) const;

  //! depth() of many points at once, the same values: points are taken cube by cube (4 mm) and
  //! only the planes that can be the nearest one within the cube are measured.
  std::vector<double> depths(const std::vector<Eigen::Vector3d>& points) const;
};

//! Hull of the points (Qhull, default options: merged facets). Throws InvalidInputError for fewer than
//! 4 points, SolverError when Qhull fails (flat or degenerate points).
ConvexHull convex_hull(const std::vector<Eigen::Vector3d>& points);

}  // namespace brainmatch::segmentation
