// Grooves in the template frame: centre lines walked on the body, their rims and blades.
#include <algorithm>
#include <cmath>

#include "detail.h"

namespace brainmatch::phantom::detail {

void add_polyline(Soup& s, const std::vector<Vector3d>& pts) {
  if (pts.size() == 1) s.add(pts[0], pts[0]);
  for (std::size_t i = 1; i < pts.size(); ++i) s.add(pts[i - 1], pts[i]);
}

void add_blade(Soup& s, const std::vector<Vector3d>& pts, const std::vector<Vector3d>& normals,
               const std::vector<double>& depth, double half_width) {
  for (std::size_t i = 0; i < pts.size(); ++i) {
    s.add(pts[i], pts[i] - std::max(0.0, depth[i] - half_width) * normals[i]);
  }
}

Soup make_rim(const std::vector<Vector3d>& main, const std::vector<Vector3d>& branch) {
  Soup s;
  add_polyline(s, main);
  add_polyline(s, branch);
  s.finish();
  return s;
}

Soup make_blade(const std::vector<Vector3d>& main, const std::vector<Vector3d>& main_n,
                const std::vector<double>& main_depth, const std::vector<Vector3d>& branch,
                const std::vector<Vector3d>& branch_n, const std::vector<double>& branch_depth,
                double width) {
  Soup s;
  add_blade(s, main, main_n, main_depth, 0.5 * width);
  add_blade(s, branch, branch_n, branch_depth, 0.5 * width);
  s.finish();
  return s;
}

std::vector<double> arc_lengths(const std::vector<Vector3d>& pts) {
  std::vector<double> s(pts.size(), 0.0);
  for (std::size_t i = 1; i < pts.size(); ++i) s[i] = s[i - 1] + (pts[i] - pts[i - 1]).norm();
  return s;
}

Walk walk_on_body(const BodyParams& body, const Vector3d& start, const Vector3d& direction, double length,
                  const std::function<double(double)>& curvature) {
  Walk w;
  Vector3d p = project_to_body(body, start);
  Vector3d n = body_normal(body, p);
  Vector3d tau = tangential(direction, n);
  w.points.push_back(p);
  double s = 0;
  while (length - s > 0.05) {
    const double h = std::min(kStep, length - s);
    const double turn = curvature(s) * h;
    tau = (std::cos(turn) * tau + std::sin(turn) * n.cross(tau)).normalized();
    const Vector3d q = project_to_body(body, p + h * tau);
    s += (q - p).norm();
    tau = (q - p).normalized();
    p = q;
    n = body_normal(body, p);
    tau = tangential(tau, n);
    w.points.push_back(p);
  }
  w.end_tangent = tau;
  return w;
}

Vector3d rotate_about(const Vector3d& v, const Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()) * v;
}

bool away_from_poles(const BodyParams& body, const std::vector<Vector3d>& pts) {
  for (const auto& p : pts) {
    if (std::abs(p.z() / body.semi_axes_mm.z()) > kPoleLimit) return false;
  }
  return true;
}

bool draw_groove(Rng& rng, const BodyParams& body, const Vector3d& start, const Vector3d& direction,
                 const GrooveShape& shape, Groove* out) {
  Groove g;
  g.width = shape.width;
  g.depth = shape.depth;
  const double k0 = rng.uniform(-1.0 / 80, 1.0 / 80);
  const double k1 = rng.uniform(0.0, 1.0 / 80);
  const double freq = rng.uniform(0.5, 1.5);
  const double phase = rng.uniform(0.0, 2 * kPi);
  const double len = shape.length;
  Walk w = walk_on_body(body, start, direction, len,
                        [&](double s) { return k0 + k1 * std::sin(2 * kPi * freq * s / len + phase); });
  g.main = std::move(w.points);
  if (g.main.size() < 8 || !away_from_poles(body, g.main)) return false;
  const auto arc = arc_lengths(g.main);
  g.length = arc.back();
  for (std::size_t i = 0; i < g.main.size(); ++i) {
    g.main_n.push_back(body_normal(body, g.main[i]));
    g.main_depth.push_back(g.depth * (0.4 + 0.6 * std::sin(kPi * arc[i] / g.length)));
  }
  if (shape.branch) {
    const int n = static_cast<int>(g.main.size());
    const int j = std::clamp(static_cast<int>(std::lround(rng.uniform(0.3, 0.7) * (n - 1))), 1, n - 2);
    const Vector3d t = tangential(g.main[j + 1] - g.main[j - 1], g.main_n[j]);
    const double angle = rng.signed_uniform(30.0, 60.0) * kPi / 180.0;
    const Vector3d dir = rotate_about(t, g.main_n[j], angle);
    const double blen = std::max(10.0, rng.uniform(0.35, 0.6) * g.length);
    const double kb = rng.uniform(-1.0 / 80, 1.0 / 80);
    Walk b = walk_on_body(body, g.main[j], dir, blen, [&](double) { return kb; });
    if (!away_from_poles(body, b.points)) return false;
    g.branch = std::move(b.points);
    g.junction = j;
    const auto barc = arc_lengths(g.branch);
    g.branch_length = barc.back();
    for (std::size_t i = 0; i < g.branch.size(); ++i) {
      g.branch_n.push_back(body_normal(body, g.branch[i]));
      g.branch_depth.push_back(g.main_depth[j] * (1.0 - 0.6 * barc[i] / g.branch_length));
    }
    // The branch must leave the main line for good: its far part stays a groove width plus
    // 3 mm away from the main line.
    Soup main_rim = make_rim(g.main, {});
    for (std::size_t i = 0; i < g.branch.size(); ++i) {
      if (barc[i] < 2 * g.width + 4) continue;
      if (soup_distance(main_rim, g.branch[i], g.width + 3) < g.width + 3) return false;
    }
  }
  g.rim = make_rim(g.main, g.branch);
  g.blade = make_blade(g.main, g.main_n, g.main_depth, g.branch, g.branch_n, g.branch_depth, g.width);
  *out = std::move(g);
  return true;
}

double rim_gap_of(const Groove& x, const Groove& y, double stop) {
  const double hw = 0.5 * (x.width + y.width);
  return soup_soup_distance(x.rim, y.rim, stop + hw) - hw;
}

double solid_gap_of(const Groove& x, const Groove& y, double stop) {
  const double hw = 0.5 * (x.width + y.width);
  return soup_soup_distance(x.blade, y.blade, stop + hw) - hw;
}

//! Area (mm²) of the body surface away from the pole caps (|z / a_z| <= kPoleLimit), by the
//! midpoint rule on a latitude-longitude grid.
double usable_area(const BodyParams& body) {
  const int nt = 180, np = 360;
  const double dt = kPi / nt, dp = 2 * kPi / np;
  auto at = [&](double t, double p) {
    return project_to_body(body, Vector3d(std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)));
  };
  double area = 0;
  for (int a = 0; a < nt; ++a) {
    const double t = (a + 0.5) * dt;
    for (int b = 0; b < np; ++b) {
      const double p = (b + 0.5) * dp;
      const Vector3d x = at(t, p);
      if (std::abs(x.z() / body.semi_axes_mm.z()) > kPoleLimit) continue;
      const Vector3d xt = (at(t + 1e-4, p) - at(t - 1e-4, p)) / 2e-4;
      const Vector3d xp = (at(t, p + 1e-4) - at(t, p - 1e-4)) / 2e-4;
      area += xt.cross(xp).norm() * dt * dp;
    }
  }
  return area;
}

}  // namespace brainmatch::phantom::detail

namespace brainmatch::phantom {

using namespace detail;

double blade_distance(const PlantedSulcus& sulcus, const Eigen::Vector3d& template_point) {
  const PlantedSulcus& s = sulcus;
  const Soup blade = make_blade(s.centre_line_template, s.centre_line_normal_template, s.centre_line_depth_mm,
                                s.branch_template, s.branch_normal_template, s.branch_depth_mm, s.width_mm);
  return soup_distance(blade, template_point);
}

double rim_gap(const PlantedSulcus& a, const PlantedSulcus& b) {
  const Soup ra = make_rim(a.centre_line_template, a.branch_template);
  const Soup rb = make_rim(b.centre_line_template, b.branch_template);
  return soup_soup_distance(ra, rb) - 0.5 * (a.width_mm + b.width_mm);
}

}  // namespace brainmatch::phantom
