#include "brainmatch/segmentation/convex_hull.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <tuple>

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

namespace {

// Of the planes `from`, those that can be the nearest plane (smallest n . x + offset
// distance below it) for some point within `radius` of `centre`: each plane's depth at such
// a point differs from its depth at the centre by at most `radius` (unit normals), so a plane
// more than 2 radius deeper at the centre than the nearest one never holds the minimum.
void near_planes(const ConvexHull& hull, const std::vector<std::size_t>& from, const Eigen::Vector3d& centre,
                 double radius, std::vector<double>& at_centre, std::vector<std::size_t>& out) {
  constexpr double kRounding = 1e-6;  // mm, far above the rounding of the plane distances
  at_centre.resize(from.size());
  double nearest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < from.size(); ++i) {
    at_centre[i] = -(hull.normals[from[i]].dot(centre) + hull.offsets[from[i]]);
    nearest = std::min(nearest, at_centre[i]);
  }
  out.clear();
  for (std::size_t i = 0; i < from.size(); ++i) {
    if (at_centre[i] <= nearest + 2 * radius + kRounding) out.push_back(from[i]);
  }
}

}  // namespace

std::vector<double> ConvexHull::depths(const std::vector<Eigen::Vector3d>& points) const {
  std::vector<double> out(points.size(), 0.0);
  if (normals.empty() || points.empty()) return out;
  // Points are binned into cubes of kCell mm, grouped in blocks of kBlock^3 cubes. The planes
  // that can be the nearest within a block (near_planes() of all planes) are narrowed to
  // those that can be within each cube of it, and only those are measured for the cube's
  // points, with depth()'s arithmetic: the minimum is the same value as over every plane.
  constexpr double kCell = 4.0;
  constexpr int kBlock = 4;
  const double cell_radius = 0.5 * std::sqrt(3.0) * kCell;
  const double block_radius = kBlock * cell_radius;
  Eigen::Vector3d lo = points.front(), hi = points.front();
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Array3i cells = ((hi - lo) / kCell).array().floor().cast<int>() + 1;
  const Eigen::Array3i blocks = (cells + kBlock - 1) / kBlock;
  const auto linear = [](const Eigen::Array3i& c, const Eigen::Array3i& size) {
    return (static_cast<std::int64_t>(c[2]) * size[1] + c[1]) * size[0] + c[0];
  };
  struct Entry {
    std::int64_t block, cell;
    std::size_t point;
    Eigen::Array3i c;
    bool operator<(const Entry& o) const {
      return std::tie(block, cell, point) < std::tie(o.block, o.cell, o.point);
    }
  };
  std::vector<Entry> order(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Array3i c = ((points[i] - lo) / kCell).array().floor().cast<int>().min(cells - 1);
    order[i] = {linear(c / kBlock, blocks), linear(c, cells), i, c};
  }
  std::sort(order.begin(), order.end());
  std::vector<std::size_t> all(normals.size()), block_planes, cell_planes;
  for (std::size_t f = 0; f < all.size(); ++f) all[f] = f;
  std::vector<double> scratch;
  const auto centre_of = [&](const Eigen::Array3i& corner, double side) {
    return Eigen::Vector3d(lo + side * (corner.cast<double>() + 0.5).matrix());
  };
  for (std::size_t b = 0; b < order.size();) {
    const Eigen::Array3i block = order[b].c / kBlock;
    near_planes(*this, all, centre_of(block, kBlock * kCell), block_radius, scratch, block_planes);
    for (; b < order.size() && order[b].block == linear(block, blocks);) {
      near_planes(*this, block_planes, centre_of(order[b].c, kCell), cell_radius, scratch, cell_planes);
      const std::int64_t cell = order[b].cell;
      for (; b < order.size() && order[b].cell == cell; ++b) {
        const Eigen::Vector3d& p = points[order[b].point];
        double d = std::numeric_limits<double>::infinity();
        for (const std::size_t f : cell_planes) d = std::min(d, -(normals[f].dot(p) + offsets[f]));
        out[order[b].point] = std::max(d, 0.0);
      }
    }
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
