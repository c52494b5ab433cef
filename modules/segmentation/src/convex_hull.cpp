#include "brainmatch/segmentation/convex_hull.h"

#include <algorithm>
#include <cstdio>
#include <limits>

#include "brainmatch/core/error.h"

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

namespace brainmatch::segmentation {

double ConvexHull::depth(const Eigen::Vector3d& p) const {
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < normals.size(); ++f) d = std::min(d, -(normals[f].dot(p) + offsets[f]));
  return std::isfinite(d) ? std::max(d, 0.0) : 0.0;
}

std::vector<double> ConvexHull::depths(const std::vector<Eigen::Vector3d>& points) const {
  const Eigen::Index f = static_cast<Eigen::Index>(normals.size());
  std::vector<double> out(points.size(), 0.0);
  if (f == 0) return out;
  // d = N P + offsets, facets down the rows and points across the columns, so that the
  // reduction over facets runs down contiguous columns.
  Eigen::Matrix<double, Eigen::Dynamic, 3> n(f, 3);
  Eigen::VectorXd off(f);
  for (Eigen::Index i = 0; i < f; ++i) {
    n.row(i) = normals[static_cast<std::size_t>(i)].transpose();
    off[i] = offsets[static_cast<std::size_t>(i)];
  }
  constexpr Eigen::Index kBlock = 512;
  Eigen::Matrix<double, 3, Eigen::Dynamic> p(3, kBlock);
  Eigen::MatrixXd d(f, kBlock);
  const Eigen::Index count = static_cast<Eigen::Index>(points.size());
  for (Eigen::Index b = 0; b < count; b += kBlock) {
    const Eigen::Index m = std::min(kBlock, count - b);
    for (Eigen::Index i = 0; i < m; ++i) p.col(i) = points[static_cast<std::size_t>(b + i)];
    d.leftCols(m).noalias() = n * p.leftCols(m);
    for (Eigen::Index i = 0; i < m; ++i)
      out[static_cast<std::size_t>(b + i)] = std::max(-(d.col(i) + off).maxCoeff(), 0.0);
  }
  return out;
}

ConvexHull convex_hull(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 4) throw InvalidInputError("convex hull: fewer than 4 points");
  std::vector<coordT> coords(points.size() * 3);
  for (std::size_t i = 0; i < points.size(); ++i)
    for (int k = 0; k < 3; ++k) coords[3 * i + k] = points[i][k];
  qhT context;
  qhT* qh = &context;
  FILE* devnull = std::fopen("/dev/null", "w");
  QHULL_LIB_CHECK
  qh_zero(qh, devnull);
  char options[] = "qhull";
  const int code =
      qh_new_qhull(qh, 3, static_cast<int>(points.size()), coords.data(), False, options, nullptr, devnull);
  ConvexHull hull;
  if (code == 0) {
    facetT* facet;
    FORALLfacets {
      hull.normals.emplace_back(facet->normal[0], facet->normal[1], facet->normal[2]);
      hull.offsets.push_back(facet->offset);
    }
  }
  qh_freeqhull(qh, !qh_ALL);
  int curlong = 0, totlong = 0;
  qh_memfreeshort(qh, &curlong, &totlong);
  if (devnull) std::fclose(devnull);
  if (code != 0)
    throw SolverError("convex hull: Qhull failed (points flat or degenerate), code " + std::to_string(code));
  return hull;
}

}  // namespace brainmatch::segmentation
