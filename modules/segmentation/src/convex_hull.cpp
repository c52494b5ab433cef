#include "brainmatch/segmentation/convex_hull.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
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
  std::vector<double> out(points.size(), 0.0);
  if (normals.empty() || points.empty()) return out;
  // Points are binned into cubes of kCell mm. For a point p within r (half the cube's
  // diagonal) of its cube's centre c, each plane's depth differs from its depth at c by at
  // most r (unit normals), so only the planes within 2r of the nearest one at c can be the
  // nearest at p: the others are skipped, and the minimum is the same value.
  constexpr double kCell = 4.0;
  const double r = 0.5 * std::sqrt(3.0) * kCell;
  constexpr double kRounding = 1e-6;  // mm, far above the rounding of the plane distances
  Eigen::Vector3d lo = points.front(), hi = points.front();
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Array3i cells = ((hi - lo) / kCell).array().floor().cast<int>() + 1;
  std::vector<std::pair<std::int64_t, std::size_t>> order(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Array3i c = ((points[i] - lo) / kCell).array().floor().cast<int>().min(cells - 1);
    order[i] = {(static_cast<std::int64_t>(c[2]) * cells[1] + c[1]) * cells[0] + c[0], i};
  }
  std::sort(order.begin(), order.end());
  const std::size_t nf = normals.size();
  std::vector<double> at_centre(nf);
  std::vector<std::size_t> near;
  for (std::size_t b = 0; b < order.size();) {
    std::size_t e = b;
    while (e < order.size() && order[e].first == order[b].first) ++e;
    const std::int64_t key = order[b].first;
    const std::int64_t plane = static_cast<std::int64_t>(cells[0]) * cells[1];
    const std::int64_t cz = key / plane, cy = (key % plane) / cells[0], cx = key % cells[0];
    const Eigen::Vector3d centre =
        lo + kCell * Eigen::Vector3d(static_cast<double>(cx) + 0.5, static_cast<double>(cy) + 0.5,
                                     static_cast<double>(cz) + 0.5);
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t f = 0; f < nf; ++f) {
      at_centre[f] = -(normals[f].dot(centre) + offsets[f]);
      nearest = std::min(nearest, at_centre[f]);
    }
    near.clear();
    for (std::size_t f = 0; f < nf; ++f) {
      if (at_centre[f] <= nearest + 2 * r + kRounding) near.push_back(f);
    }
    for (std::size_t i = b; i < e; ++i) {
      const Eigen::Vector3d& p = points[order[i].second];
      // The same arithmetic as depth(), over the planes that can hold the minimum.
      double d = std::numeric_limits<double>::infinity();
      for (const std::size_t f : near) d = std::min(d, -(normals[f].dot(p) + offsets[f]));
      out[order[i].second] = std::max(d, 0.0);
    }
    b = e;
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
