// Segment sets ("soups") with bounding-sphere chunks: least distances to points and to each other.
#include <algorithm>
#include <cmath>

#include "detail.h"

namespace brainmatch::phantom::detail {

double point_segment_distance(const Vector3d& p, const Vector3d& a, const Vector3d& b) {
  const Vector3d d = b - a;
  const double dd = d.squaredNorm();
  const double t = dd > 0 ? std::clamp((p - a).dot(d) / dd, 0.0, 1.0) : 0.0;
  return (a + t * d - p).norm();
}

//! Least distance between segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision
//! Detection, 5.1.9).
double segment_segment_distance(const Vector3d& p1, const Vector3d& q1, const Vector3d& p2,
                                const Vector3d& q2) {
  const Vector3d d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  constexpr double kTiny = 1e-14;
  if (a <= kTiny && e <= kTiny) return r.norm();
  if (a <= kTiny) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kTiny) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;
      s = denom > kTiny ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return (p1 + d1 * s - (p2 + d2 * t)).norm();
}

double box_distance(const Eigen::AlignedBox3d& box, const Vector3d& p) {
  return (p - p.cwiseMax(box.min()).cwiseMin(box.max())).norm();
}

double box_box_distance(const Eigen::AlignedBox3d& x, const Eigen::AlignedBox3d& y) {
  const Vector3d gap = (x.min() - y.max()).cwiseMax(y.min() - x.max()).cwiseMax(0.0);
  return gap.norm();
}

//! Least distance from p to the soup, or some value >= stop when it is at least stop.
double soup_distance(const Soup& s, const Vector3d& p, double stop) {
  if (box_distance(s.box, p) >= stop) return stop;
  double best = stop;
  for (const auto& c : s.chunks) {
    if ((p - c.centre).norm() - c.radius >= best) continue;
    for (int i = c.begin; i < c.end; ++i) best = std::min(best, point_segment_distance(p, s.a[i], s.b[i]));
  }
  return best;
}

//! Least distance between two soups, or some value >= stop when it is at least stop.
double soup_soup_distance(const Soup& x, const Soup& y, double stop) {
  if (box_box_distance(x.box, y.box) >= stop) return stop;
  double best = stop;
  for (const auto& cx : x.chunks) {
    for (const auto& cy : y.chunks) {
      if ((cx.centre - cy.centre).norm() - cx.radius - cy.radius >= best) continue;
      for (int i = cx.begin; i < cx.end; ++i) {
        for (int j = cy.begin; j < cy.end; ++j) {
          best = std::min(best, segment_segment_distance(x.a[i], x.b[i], y.a[j], y.b[j]));
        }
      }
    }
  }
  return best;
}

}  // namespace brainmatch::phantom::detail
