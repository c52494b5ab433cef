#include "brainmatch/morphometry/thickness.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>

#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/matching/nearest.h"

namespace brainmatch::morphometry {

using Eigen::Vector3d;

Vector3d closest_point_on_triangle(const Vector3d& p, const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = va + vb + vc;
  if (!(std::fabs(denom) > 0)) return a;  // a degenerate (zero-area) triangle
  const double v = vb / denom, w = vc / denom;
  return a + ab * v + ac * w;
}

struct ClosestPointOnSurface::Impl {
  const mesh::TriangleMesh& surface;
  int candidates;
  std::shared_ptr<const matching::NearestPoints> shared;
  const matching::NearestPoints& tree;
  std::vector<int> first;  // faces around vertex i: around[first[i] .. first[i + 1])
  std::vector<int> around;
  Impl(const mesh::TriangleMesh& s, int k, std::shared_ptr<const matching::NearestPoints> t)
      : surface(s),
        candidates(k),
        shared(t ? t : std::make_shared<const matching::NearestPoints>(s.vertices)),
        tree(*shared) {
    if (t && !tree.holds(s.vertices))
      throw InvalidInputError("closest points on a surface: the k-d tree given was built on other points");
    const std::size_t n = s.vertices.size();
    first.assign(n + 1, 0);
    for (const auto& f : s.faces)
      for (int v : f) ++first[static_cast<std::size_t>(v) + 1];
    for (std::size_t i = 0; i < n; ++i) first[i + 1] += first[i];
    around.resize(static_cast<std::size_t>(first[n]));
    std::vector<int> fill(first.begin(), first.end() - 1);
    for (std::size_t f = 0; f < s.faces.size(); ++f)
      for (int v : s.faces[f]) around[static_cast<std::size_t>(fill[static_cast<std::size_t>(v)]++)] = static_cast<int>(f);
  }
};

ClosestPointOnSurface::ClosestPointOnSurface(const mesh::TriangleMesh& surface, int candidates)
    : impl_(new Impl(surface, std::clamp(candidates, 1, kMaxCandidates), nullptr)) {}

ClosestPointOnSurface::ClosestPointOnSurface(const mesh::TriangleMesh& surface,
                                             std::shared_ptr<const matching::NearestPoints> tree,
                                             int candidates)
    : impl_(new Impl(surface, std::clamp(candidates, 1, kMaxCandidates), std::move(tree))) {}

ClosestPointOnSurface::~ClosestPointOnSurface() { delete impl_; }

Vector3d ClosestPointOnSurface::closest(const Vector3d& q) const {
  Walk fresh;
  return closest(q, &fresh);
}

Vector3d ClosestPointOnSurface::closest(const Vector3d& q, Walk* walk) const {
  const Impl& m = *impl_;
  unsigned index[kMaxCandidates];
  double dist2[kMaxCandidates];
  const int k = m.candidates;
  const int found = m.tree.nearest_from(q, walk->q, walk->last_d2, k, index, dist2);
  walk->q = q;
  walk->last_d2 = found == k ? dist2[k - 1] : -1;
  Vector3d best = q;
  double best_d2 = std::numeric_limits<double>::infinity();
  // The candidates are neighbours: their fans share faces. A face met again gives the same
  // point, which cannot be nearer than the best by then (the best only gets nearer), so each
  // face is tested once (faces beyond the list's room are tested again: the same answer).
  constexpr int kSeen = 96;
  int seen[kSeen];
  int seen_count = 0;
  for (int c = 0; c < found; ++c) {
    const auto v = static_cast<std::size_t>(index[c]);
    if (dist2[c] < best_d2) {  // the vertex itself
      best_d2 = dist2[c];
      best = m.surface.vertices[v];
    }
    for (int i = m.first[v]; i < m.first[v + 1]; ++i) {
      const int face = m.around[static_cast<std::size_t>(i)];
      if (c > 0 && std::find(seen, seen + seen_count, face) != seen + seen_count) continue;
      if (seen_count < kSeen) seen[seen_count++] = face;
      const auto& f = m.surface.faces[static_cast<std::size_t>(face)];
      const Vector3d p = closest_point_on_triangle(q, m.surface.vertices[f[0]], m.surface.vertices[f[1]],
                                                   m.surface.vertices[f[2]]);
      const double e2 = (p - q).squaredNorm();
      if (e2 < best_d2) {
        best_d2 = e2;
        best = p;
      }
    }
  }
  return best;
}

std::vector<double> cortical_thickness(const mesh::TriangleMesh& from, const mesh::TriangleMesh& to,
                                       int threads,
                                       std::shared_ptr<const matching::NearestPoints> from_tree) {
  std::vector<double> t(from.vertices.size(), 0.0);
  if (from.vertices.empty() || to.vertices.empty()) return t;
  const ClosestPointOnSurface on_to(to), on_from(from, std::move(from_tree));
  run_ranges(static_cast<long long>(t.size()), 64, threads, [&](long long begin, long long end) {
    ClosestPointOnSurface::Walk to_walk, from_walk;  // consecutive vertices are near each other
    for (long long i = begin; i < end; ++i) {
      const Vector3d& v = from.vertices[static_cast<std::size_t>(i)];
      const Vector3d p = on_to.closest(v, &to_walk);
      const Vector3d w = on_from.closest(p, &from_walk);
      t[static_cast<std::size_t>(i)] = std::min(kMaxThicknessMm, 0.5 * ((p - v).norm() + (w - p).norm()));
    }
  });
  return t;
}

}  // namespace brainmatch::morphometry
