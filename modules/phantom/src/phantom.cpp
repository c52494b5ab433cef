#include "brainmatch/phantom/phantom.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <utility>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"
#include "brainmatch/isosurface/marching_cubes.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/volume/io.h"

namespace brainmatch::phantom {

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using nlohmann::json;

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// Generation constants (documented in README.md).
constexpr double kShapeAmplitude = 0.07;  // sum of |shape coefficients|
constexpr double kStep = 0.5;             // centre-line point spacing, mm
constexpr double kLengthMin = 20.0;       // centre-line length range, mm (upper end shrinks with K)
constexpr double kLengthMax = 45.0, kLengthMaxFloor = 24.0;
constexpr double kPackingDensity = 0.55;  // share of the usable surface the K stadiums may cover
constexpr double kWidthMaxMm = 9.0;       // widths are 2..6 voxels but never above 9 mm
constexpr double kDepthMin = 3.0, kDepthMax = 15.0;
constexpr double kWidthMinVoxels = 2.0, kWidthMaxVoxels = 6.0;
constexpr double kNearMin = 4.0, kNearMax = 7.0;  // rim gap of neighbours, mm
constexpr double kFarMin = 18.0;                  // rim gap of every other pair, mm
constexpr double kSolidMin = 3.0;                 // least 3-D gap between any two grooves, mm
constexpr double kPoleLimit = 0.9;                // |z / a_z| of every centre-line point
constexpr int kRbfCount = 6;
constexpr double kRbfSigma = 30.0;
constexpr double kMaxLipschitz = 0.2;
constexpr int kMaxRestarts = 40;

// ---------------------------------------------------------------------------------------------
// Random numbers: std::mt19937_64 (fully specified by the standard) with our own mappings, so
// the bytes do not depend on the standard library's distributions. One stream per purpose, so
// that e.g. the noise never shifts the anatomy.
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

enum class Stream : std::uint64_t { kBody = 1, kDeformation = 2, kBias = 3, kPlacement = 4, kNoise = 5 };

class Rng {
 public:
  Rng(std::uint64_t seed, Stream stream)
      : engine_(splitmix64(seed ^ splitmix64(static_cast<std::uint64_t>(stream)))) {}
  //! Uniform in (0, 1), never 0 or 1.
  double uniform() { return (static_cast<double>(engine_() >> 11) + 0.5) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int below(int n) { return std::min(n - 1, static_cast<int>(uniform() * n)); }
  bool chance(double p) { return uniform() < p; }
  //! Standard normal by Box-Muller (both values used).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double r = std::sqrt(-2.0 * std::log(uniform()));
    const double a = 2.0 * kPi * uniform();
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }
  Vector3d unit_vector() {
    for (;;) {
      const Vector3d v(normal(), normal(), normal());
      const double n = v.norm();
      if (n > 1e-6) return v / n;
    }
  }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Body.
constexpr int kShapeTerms = 9;

void shape_monomials(const Vector3d& u, double* m, Vector3d* grad) {
  const double x = u.x(), y = u.y(), z = u.z();
  const double c = 3.0 * std::sqrt(3.0);
  m[0] = x;
  m[1] = y;
  m[2] = z;
  m[3] = x * y;
  m[4] = y * z;
  m[5] = z * x;
  m[6] = x * x - y * y;
  m[7] = 0.5 * (3.0 * z * z - 1.0);
  m[8] = c * x * y * z;
  if (grad == nullptr) return;
  grad[0] = {1, 0, 0};
  grad[1] = {0, 1, 0};
  grad[2] = {0, 0, 1};
  grad[3] = {y, x, 0};
  grad[4] = {0, z, y};
  grad[5] = {z, 0, x};
  grad[6] = {2 * x, -2 * y, 0};
  grad[7] = {0, 0, 3 * z};
  grad[8] = {c * y * z, c * x * z, c * x * y};
}

double shape_eps(const BodyParams& body, const Vector3d& u) {
  double m[kShapeTerms];
  shape_monomials(u, m, nullptr);
  double e = 0;
  for (int i = 0; i < kShapeTerms; ++i) e += body.shape[i] * m[i];
  return e;
}

//! G(p) = k(p) / (1 + eps(p/|p|)) - 1 and its gradient.
double body_level(const BodyParams& body, const Vector3d& p, Vector3d* gradient) {
  const Vector3d& a = body.semi_axes_mm;
  const double r = p.norm();
  if (r < 1e-9) {
    *gradient = Vector3d::Zero();
    return -1.0;
  }
  const Vector3d u = p / r;
  double m[kShapeTerms];
  Vector3d gm[kShapeTerms];
  shape_monomials(u, m, gm);
  double eps = 0;
  Vector3d geps_u = Vector3d::Zero();
  for (int i = 0; i < kShapeTerms; ++i) {
    eps += body.shape[i] * m[i];
    geps_u += body.shape[i] * gm[i];
  }
  const Vector3d geps = (geps_u - u * u.dot(geps_u)) / r;
  const Vector3d q = p.cwiseQuotient(a);
  const double k = q.norm();
  const Vector3d gk = q.cwiseQuotient(a) / k;
  const double s = 1.0 + eps;
  *gradient = gk / s - (k / (s * s)) * geps;
  return k / s - 1.0;
}

Vector3d tangential(const Vector3d& v, const Vector3d& n) { return (v - n * n.dot(v)).normalized(); }

// ---------------------------------------------------------------------------------------------
// Segment sets with bounding-sphere chunks, for fast least distances.
struct Soup {
  struct Chunk {
    Vector3d centre;
    double radius;
    int begin, end;
  };
  std::vector<Vector3d> a, b;
  std::vector<Chunk> chunks;
  Eigen::AlignedBox3d box;

  void add(const Vector3d& p, const Vector3d& q) {
    a.push_back(p);
    b.push_back(q);
  }
  void finish(int chunk_size = 8) {
    chunks.clear();
    box.setEmpty();
    const int n = static_cast<int>(a.size());
    for (int s = 0; s < n; s += chunk_size) {
      const int e = std::min(n, s + chunk_size);
      Vector3d c = Vector3d::Zero();
      for (int i = s; i < e; ++i) c += a[i] + b[i];
      c /= 2.0 * (e - s);
      double r = 0;
      for (int i = s; i < e; ++i) r = std::max({r, (a[i] - c).norm(), (b[i] - c).norm()});
      chunks.push_back({c, r, s, e});
      for (int i = s; i < e; ++i) {
        box.extend(a[i]);
        box.extend(b[i]);
      }
    }
  }
};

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
double soup_distance(const Soup& s, const Vector3d& p, double stop = kInf) {
  if (box_distance(s.box, p) >= stop) return stop;
  double best = stop;
  for (const auto& c : s.chunks) {
    if ((p - c.centre).norm() - c.radius >= best) continue;
    for (int i = c.begin; i < c.end; ++i) best = std::min(best, point_segment_distance(p, s.a[i], s.b[i]));
  }
  return best;
}

//! Least distance between two soups, or some value >= stop when it is at least stop.
double soup_soup_distance(const Soup& x, const Soup& y, double stop = kInf) {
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

// ---------------------------------------------------------------------------------------------
// Grooves in the template frame.
struct Groove {
  std::vector<Vector3d> main, branch, main_n, branch_n;
  std::vector<double> main_depth, branch_depth;
  int junction = -1;
  double width = 0, depth = 0, length = 0, branch_length = 0;
  Soup rim, blade;
};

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

struct Walk {
  std::vector<Vector3d> points;
  Vector3d end_tangent;
};

//! Walks on the body surface from `start` in `direction` for `length` mm, turning with geodesic
//! curvature `curvature(s)` (1/mm, positive: counter-clockwise seen from outside).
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

struct GrooveShape {
  double width = 0, depth = 0, length = 0;
  bool branch = false;
};

//! Draws one groove of the given shape starting at `start` heading `direction`; returns false
//! when it strays onto a pole cap or its branch folds back onto the main line.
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
    const double angle = rng.uniform(30.0, 60.0) * kPi / 180.0 * (rng.chance(0.5) ? 1.0 : -1.0);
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

double rim_gap_of(const Groove& x, const Groove& y, double stop = kInf) {
  const double hw = 0.5 * (x.width + y.width);
  return soup_soup_distance(x.rim, y.rim, stop + hw) - hw;
}

double solid_gap_of(const Groove& x, const Groove& y, double stop = kInf) {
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

// ---------------------------------------------------------------------------------------------
// Placement: clusters of nearly touching sulci (a root and 1..3 leaves) far from everything else.
struct Placed {
  Groove groove;
  int cluster = -1;
  int parent = -1;  // index into the placed list, -1 for a root
  double parent_gap = 0;
};

class Placer {
 public:
  Placer(const BodyParams& body, const PhantomOptions& o, Rng& rng) : body_(body), o_(o), rng_(rng) {
    width_min_ = kWidthMinVoxels * o.voxel_mm;
    width_max_ = std::min(kWidthMaxVoxels * o.voxel_mm, kWidthMaxMm);
    // Longest centre line: K stadiums of radius r = kFarMin / 2 + mean half-width around
    // lines of mean length must fit into kPackingDensity of the usable body surface.
    const double r = 0.5 * kFarMin + 0.25 * (width_min_ + width_max_);
    const double mean_length = (kPackingDensity * usable_area(body) / o.sulci - kPi * r * r) / (2 * r);
    length_max_ = std::clamp(2 * mean_length - kLengthMin, kLengthMaxFloor, kLengthMax);
  }

  //! Places everything; returns the placed sulci in placement order.
  std::vector<Placed> place(int* restarts) {
    const int k = o_.sulci;
    // Neighbour structure: a third to a half of the sulci sit in clusters of 2..4.
    const int with = std::max(2, static_cast<int>(std::lround(k * rng_.uniform(0.34, 0.5))));
    std::vector<int> sizes;
    for (int r = with; r > 0;) {
      int s = r;
      if (r > 3) {
        const double u = rng_.uniform();
        s = u < 0.55 ? 2 : (u < 0.85 ? 3 : 4);
        if (r - s == 1) s = s == 4 ? 3 : s + 1;
      }
      sizes.push_back(s);
      r -= s;
    }
    std::sort(sizes.rbegin(), sizes.rend());
    const int singles = k - with;
    // Which sulci (in placement order) branch: round(K / 4) of them.
    std::vector<int> order(k);
    for (int i = 0; i < k; ++i) order[i] = i;
    shuffle(order);
    branch_.assign(k, false);
    const int branches = std::max(1, static_cast<int>(std::lround(k / 4.0)));
    for (int i = 0; i < branches; ++i) branch_[order[i]] = true;

    for (int attempt = 0; attempt < kMaxRestarts; ++attempt) {
      placed_.clear();
      bool ok = true;
      for (std::size_t c = 0; c < sizes.size() && ok; ++c) ok = place_cluster(static_cast<int>(c), sizes[c]);
      for (int s = 0; s < singles && ok; ++s) ok = place_single(static_cast<int>(sizes.size()) + s);
      if (ok) {
        *restarts = attempt;
        return std::move(placed_);
      }
    }
    throw SolverError("phantom: could not place " + std::to_string(k) +
                      " sulci with the required gaps on this body; use fewer sulci or larger semi-axes");
  }

  void shuffle(std::vector<int>& v) {
    for (int i = static_cast<int>(v.size()) - 1; i > 0; --i) std::swap(v[i], v[rng_.below(i + 1)]);
  }

 private:
  GrooveShape draw_shape(int index, double length_min) {
    GrooveShape s;
    s.width = rng_.uniform(width_min_, width_max_);
    s.depth = rng_.uniform(std::max(kDepthMin, 0.5 * s.width + 1.5), kDepthMax);
    s.length = rng_.uniform(std::min(length_min, length_max_), length_max_);
    s.branch = branch_[index];
    return s;
  }

  //! A groove anywhere away from the pole caps; `fixed` rejects a start point that is already
  //! too close to a placed groove before the walk is made.
  bool draw_root(int index, double length_min, const std::vector<const Groove*>& fixed, Groove* g) {
    const GrooveShape shape = draw_shape(index, length_min);
    const Vector3d u = rng_.unit_vector();
    const double a = rng_.uniform(0.0, 2 * kPi);
    const Vector3d p = project_to_body(body_, u);
    if (std::abs(p.z() / body_.semi_axes_mm.z()) > kPoleLimit - 0.05) return false;
    for (const Groove* h : fixed) {
      const double need = kFarMin + 0.5 * (shape.width + h->width);
      if (soup_distance(h->rim, p, need) < need) return false;
    }
    const Vector3d n = body_normal(body_, p);
    Vector3d e1 = n.cross(Vector3d::UnitZ());
    if (e1.norm() < 1e-6) e1 = n.cross(Vector3d::UnitX());
    e1.normalize();
    const Vector3d dir = std::cos(a) * e1 + std::sin(a) * n.cross(e1);
    return draw_groove(rng_, body_, p, dir, shape, g);
  }

  //! Least rim gap to the non-neighbours among `others`, or -1 when a constraint fails.
  //! `parent` is the index into `others` of the one sulcus it must neighbour (-1: none).
  double check(const Groove& g, const std::vector<const Groove*>& others, int parent, double* parent_gap) {
    double least = kInf;
    for (int i = 0; i < static_cast<int>(others.size()); ++i) {
      const Groove& h = *others[i];
      if (i == parent) {
        const double rim = rim_gap_of(g, h);
        if (rim < kNearMin || rim > kNearMax) return -1;
        if (solid_gap_of(g, h, kSolidMin) < kSolidMin) return -1;
        *parent_gap = rim;
      } else {
        const double rim = rim_gap_of(g, h, kFarMin);
        if (rim < kFarMin) return -1;
        if (solid_gap_of(g, h, kSolidMin) < kSolidMin) return -1;
        least = std::min(least, rim);
      }
    }
    return least;
  }

  std::vector<const Groove*> placed_grooves() const {
    std::vector<const Groove*> v;
    for (const auto& p : placed_) v.push_back(&p.groove);
    return v;
  }

  enum class Slot { kEnd0, kEnd1, kSide };
  //! Where a leaf sits on its root: beyond an end, or beside it at an arc fraction in [lo, hi].
  struct LeafPlan {
    Slot slot;
    double lo, hi;
  };

  //! Leaf slots of a cluster: never both sides of the root, so the leaves stay far apart.
  std::vector<LeafPlan> leaf_plan(int size) {
    std::vector<LeafPlan> plan;
    if (size == 2) {
      const int r = rng_.below(3);
      plan.push_back({r == 0 ? Slot::kEnd0 : (r == 1 ? Slot::kEnd1 : Slot::kSide), 0.25, 0.75});
    } else if (size == 3) {
      if (rng_.chance(0.4)) {
        plan.push_back({Slot::kEnd0, 0, 0});
        plan.push_back({Slot::kEnd1, 0, 0});
      } else if (rng_.chance(0.5)) {
        plan.push_back({Slot::kEnd0, 0, 0});
        plan.push_back({Slot::kSide, 0.55, 0.8});
      } else {
        plan.push_back({Slot::kEnd1, 0, 0});
        plan.push_back({Slot::kSide, 0.2, 0.45});
      }
    } else {
      plan.push_back({Slot::kEnd0, 0, 0});
      plan.push_back({Slot::kEnd1, 0, 0});
      plan.push_back({Slot::kSide, 0.4, 0.6});
    }
    return plan;
  }

  bool draw_leaf(int index, const Groove& parent, const LeafPlan& plan, Groove* g) {
    const GrooveShape shape = draw_shape(index, kLengthMin);
    const double gap = rng_.uniform(4.6, 6.4);
    const double reach = 0.5 * (parent.width + shape.width) + gap;
    const int n = static_cast<int>(parent.main.size());
    Vector3d from, dir;
    double spread = 35.0;
    if (plan.slot == Slot::kSide) {
      const int i =
          std::clamp(static_cast<int>(std::lround(rng_.uniform(plan.lo, plan.hi) * (n - 1))), 1, n - 2);
      const Vector3d t = tangential(parent.main[i + 1] - parent.main[i - 1], parent.main_n[i]);
      from = parent.main[i];
      dir = parent.main_n[i].cross(t) * (rng_.chance(0.5) ? 1.0 : -1.0);
      spread = 40.0;
    } else if (plan.slot == Slot::kEnd0) {
      from = parent.main[0];
      dir = parent.main[0] - parent.main[1];
    } else {
      from = parent.main[n - 1];
      dir = parent.main[n - 1] - parent.main[n - 2];
    }
    const Walk hop = walk_on_body(body_, from, dir, reach, [](double) { return 0.0; });
    const Vector3d start = hop.points.back();
    const Vector3d turned =
        rotate_about(hop.end_tangent, body_normal(body_, start), rng_.uniform(-spread, spread) * kPi / 180.0);
    return draw_groove(rng_, body_, start, turned, shape, g);
  }

  //! A cluster packs densely: of the first few feasible placements, the one closest to the
  //! sulci already placed.
  bool place_cluster(int cluster, int size) {
    const int first = static_cast<int>(placed_.size());
    const auto fixed = placed_grooves();
    std::vector<Placed> best;
    double best_gap = kInf;
    int feasible = 0;
    for (int root_try = 0; root_try < 1500 && feasible < 3; ++root_try) {
      Groove root;
      if (!draw_root(first, size == 4 ? 32.0 : kLengthMin, fixed, &root)) continue;
      double unused = 0;
      const double least_root = check(root, fixed, -1, &unused);
      if (least_root < 0) continue;
      const std::vector<LeafPlan> plan = leaf_plan(size);
      std::vector<Placed> members;
      members.push_back({std::move(root), cluster, -1, 0});
      double least = least_root;
      bool ok = true;
      for (std::size_t s = 0; s < plan.size() && ok; ++s) {
        ok = false;
        for (int leaf_try = 0; leaf_try < 40 && !ok; ++leaf_try) {
          Groove leaf;
          const int index = first + 1 + static_cast<int>(s);
          if (!draw_leaf(index, members[0].groove, plan[s], &leaf)) continue;
          auto others = fixed;
          for (const auto& m : members) others.push_back(&m.groove);
          double gap = 0;
          const double l = check(leaf, others, static_cast<int>(fixed.size()), &gap);
          if (l < 0) continue;
          least = std::min(least, l);
          members.push_back({std::move(leaf), cluster, first, gap});
          ok = true;
        }
      }
      if (!ok) continue;
      ++feasible;
      if (least < best_gap || best.empty()) {
        best_gap = least;
        best = std::move(members);
      }
    }
    if (feasible == 0) return false;
    for (auto& m : best) placed_.push_back(std::move(m));
    return true;
  }

  //! Singles pack densely too: of the first few feasible candidates, the one closest to the others.
  bool place_single(int cluster) {
    const int index = static_cast<int>(placed_.size());
    const auto fixed = placed_grooves();
    Groove best;
    double best_gap = kInf;
    int feasible = 0;
    for (int t = 0; t < 3000 && feasible < 6; ++t) {
      Groove g;
      if (!draw_root(index, kLengthMin, fixed, &g)) continue;
      double unused = 0;
      const double least = check(g, fixed, -1, &unused);
      if (least < 0) continue;
      ++feasible;
      if (least < best_gap) {
        best_gap = least;
        best = std::move(g);
      }
    }
    if (feasible == 0) return false;
    placed_.push_back({std::move(best), cluster, -1, 0});
    return true;
  }

  const BodyParams& body_;
  const PhantomOptions& o_;
  Rng& rng_;
  double width_min_ = 0, width_max_ = 0;
  double length_max_ = kLengthMax;
  std::vector<bool> branch_;
  std::vector<Placed> placed_;
};

// ---------------------------------------------------------------------------------------------
// Deformation.
Vector3d rbf_sum(const DeformationParams& d, const Vector3d& p) {
  Vector3d u = Vector3d::Zero();
  const double inv = 1.0 / (2.0 * d.sigma_mm * d.sigma_mm);
  for (std::size_t i = 0; i < d.rbf_centres.size(); ++i) {
    u += d.rbf_weights[i] * std::exp(-(p - d.rbf_centres[i]).squaredNorm() * inv);
  }
  return u;
}

Matrix3d rbf_jacobian(const DeformationParams& d, const Vector3d& p) {
  Matrix3d j = Matrix3d::Zero();
  const double s2 = d.sigma_mm * d.sigma_mm;
  for (std::size_t i = 0; i < d.rbf_centres.size(); ++i) {
    const Vector3d r = p - d.rbf_centres[i];
    const double g = std::exp(-r.squaredNorm() / (2.0 * s2));
    j -= (g / s2) * d.rbf_weights[i] * r.transpose();
  }
  return j;
}

Vector3d invert_from(const DeformationParams& d, const Vector3d& x, Vector3d p, double tol) {
  const Vector3d base = x - d.translation - d.rotation_centre;
  for (int it = 0; it < 200; ++it) {
    const Vector3d next = d.rotation_centre + d.rotation.transpose() * (base - rbf_sum(d, p));
    const double step = (next - p).norm();
    p = next;
    if (step < tol) break;
  }
  return p;
}

//! Template points of the head (body plus grey and CSF) on a 3 mm lattice.
std::vector<Vector3d> head_samples(const BodyParams& body, double outer) {
  std::vector<Vector3d> pts;
  const Vector3d ext = body.semi_axes_mm * (1.0 + kShapeAmplitude) + Vector3d::Constant(outer + 3);
  const double h = 3.0;
  for (double z = -ext.z(); z <= ext.z(); z += h)
    for (double y = -ext.y(); y <= ext.y(); y += h)
      for (double x = -ext.x(); x <= ext.x(); x += h) {
        const Vector3d p(x, y, z);
        if (body_signed_distance(body, p) <= outer) pts.push_back(p);
      }
  return pts;
}

DeformationParams make_deformation(const PhantomOptions& o, const BodyParams& body, double outer) {
  Rng rng(o.seed, Stream::kDeformation);
  // Every draw is made whatever deform_mm is, so the stream stays aligned.
  const Vector3d axis = rng.unit_vector();
  const double rot_fraction = rng.uniform(0.5, 0.95) * (rng.chance(0.5) ? 1.0 : -1.0);
  const Vector3d t_dir = rng.unit_vector();
  const double t_fraction = rng.uniform(0.5, 0.95);
  DeformationParams d;
  d.sigma_mm = kRbfSigma;
  if (o.deform_mm <= 0) return d;
  const auto samples = head_samples(body, outer);
  double r_perp = 0;
  for (const auto& p : samples) r_perp = std::max(r_perp, (p - axis * axis.dot(p)).norm());
  const double rot_disp = 0.25 * std::abs(rot_fraction) * o.deform_mm;
  const double angle =
      2.0 * std::asin(std::min(1.0, rot_disp / (2.0 * r_perp))) * (rot_fraction < 0 ? -1 : 1);
  d.rotation = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  d.translation = 0.25 * t_fraction * o.deform_mm * t_dir;

  DeformationParams best;
  double best_lip = kInf;
  for (int attempt = 0; attempt < 50; ++attempt) {
    DeformationParams c = d;
    for (int i = 0; i < kRbfCount; ++i) {
      Vector3d q;
      do {
        q = Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
      } while (q.squaredNorm() > 1.0);
      c.rbf_centres.push_back(0.8 * q.cwiseProduct(body.semi_axes_mm));
      c.rbf_weights.push_back(Vector3d(rng.normal(), rng.normal(), rng.normal()));
    }
    double umax = 0;
    for (const auto& p : samples) umax = std::max(umax, rbf_sum(c, p).norm());
    const double scale = 0.5 * o.deform_mm / umax;
    for (auto& w : c.rbf_weights) w *= scale;
    double lip = 0;
    for (const auto& p : samples) lip = std::max(lip, rbf_jacobian(c, p).norm());
    if (lip < best_lip) {
      best_lip = lip;
      best = c;
    }
    if (lip <= kMaxLipschitz) break;
  }
  best.lipschitz = best_lip;
  for (const auto& p : samples) {
    best.rigid_max_mm = std::max(
        best.rigid_max_mm,
        (best.rotation * (p - best.rotation_centre) + best.rotation_centre + best.translation - p).norm());
    best.nonlinear_max_mm = std::max(best.nonlinear_max_mm, rbf_sum(best, p).norm());
  }
  return best;
}

// ---------------------------------------------------------------------------------------------
// Tissue intensities from the signed distance to the white surface.
struct Tissue {
  double white, grey, csf, grey_mm, csf_mm, ramp;
  double ramp_at(double x) const { return std::clamp(x / ramp + 0.5, 0.0, 1.0); }
  double intensity(double d) const {
    return white + (grey - white) * ramp_at(d) + (csf - grey) * ramp_at(d - grey_mm) +
           (0.0 - csf) * ramp_at(d - grey_mm - csf_mm);
  }
  double outer() const { return grey_mm + csf_mm + 0.5 * ramp; }
};

// The head's layers beyond the brain's CSF (PhantomOptions::head), by body distance.
constexpr double kHeadCsfMm = 2.5, kSkullMm = 6.0, kMuscleMm = 3.0, kFatMm = 3.0;
constexpr double kSkullFraction = 0.1, kFatFraction = 1.3;  // of the white intensity

struct HeadLayers {
  const Tissue& t;
  double skull, fat;
  double start() const { return t.grey_mm + t.csf_mm; }
  double outer() const { return start() + kHeadCsfMm + kSkullMm + kMuscleMm + kFatMm + 0.5 * t.ramp; }
  // Added to Tissue::intensity: keeps the CSF past its end, then skull, muscle, fat, air.
  double added(double d) const {
    const double s0 = start() + kHeadCsfMm, m0 = s0 + kSkullMm, f0 = m0 + kMuscleMm, a0 = f0 + kFatMm;
    return t.csf * t.ramp_at(d - start()) + (skull - t.csf) * t.ramp_at(d - s0) +
           (t.grey - skull) * t.ramp_at(d - m0) + (fat - t.grey) * t.ramp_at(d - f0) +
           (0.0 - fat) * t.ramp_at(d - a0);
  }
};

json v3(const Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json polyline(const std::vector<Vector3d>& pts) {
  json a = json::array();
  for (const auto& p : pts) a.push_back(v3(p));
  return a;
}

json matrix_rows(const Eigen::MatrixXd& m) {
  json a = json::array();
  for (int i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (int j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    a.push_back(row);
  }
  return a;
}

json deformation_json(const DeformationParams& d) {
  json rbf = json::array();
  for (std::size_t i = 0; i < d.rbf_centres.size(); ++i) {
    rbf.push_back({{"centre", v3(d.rbf_centres[i])}, {"weight", v3(d.rbf_weights[i])}});
  }
  return {{"model",
           "x = R (p - c) + c + t + sum_i w_i exp(-|p - c_i|^2 / (2 sigma^2)); p: template mm, "
           "x: world RAS mm of t1.nii.gz"},
          {"inverse",
           "p <- c + R^T (x - t - c - sum_i w_i exp(-|p - c_i|^2 / (2 sigma^2))), "
           "fixed point from p = c + R^T (x - t - c) (a contraction: lipschitz < 1)"},
          {"rotation", matrix_rows(d.rotation)},
          {"rotation_centre", v3(d.rotation_centre)},
          {"translation", v3(d.translation)},
          {"sigma_mm", d.sigma_mm},
          {"rbf", rbf},
          {"rigid_max_mm", d.rigid_max_mm},
          {"nonlinear_max_mm", d.nonlinear_max_mm},
          {"lipschitz", d.lipschitz}};
}

json options_json(const PhantomOptions& o) {
  return {{"seed", o.seed},
          {"sulci", o.sulci},
          {"voxel_mm", o.voxel_mm},
          {"spacing", v3(o.grid_spacing())},
          {"oblique_deg", o.oblique_deg},
          {"oblique_axis", v3(Vector3d(1, 2, 3).normalized())},
          {"mirrored", o.mirrored},
          {"noise", o.noise},
          {"noise_background", o.noise_background},
          {"head", o.head},
          {"bias", o.bias},
          {"deform_mm", o.deform_mm},
          {"semi_axes_mm", v3(o.semi_axes_mm)},
          {"grey_mm", o.grey_mm},
          {"csf_mm", o.csf_mm}};
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Public functions.

void PhantomOptions::validate() const {
  auto fail = [](const std::string& what) { throw InvalidInputError("phantom: " + what); };
  auto finite = [](double v) { return std::isfinite(v); };
  if (sulci < 6 || sulci > 30) fail("sulci must be 6..30 (got " + std::to_string(sulci) + ")");
  if (!finite(voxel_mm) || voxel_mm < 0.5 || voxel_mm > 2.0) fail("voxel_mm must be 0.5..2");
  const bool spacing_set = !spacing.isZero(0);
  if (spacing_set && !(spacing.allFinite() && spacing.minCoeff() >= 0.5 && spacing.maxCoeff() <= 3.0)) {
    fail("spacing must be 0.5..3 mm on every axis (or all zero for voxel_mm)");
  }
  if (!finite(oblique_deg) || std::abs(oblique_deg) > 180) fail("oblique_deg must be -180..180");
  if (!finite(noise) || noise < 0 || noise > 0.5)
    fail("noise must be 0..0.5 (a fraction of the white intensity)");
  if (!finite(bias) || bias < 0 || bias > 0.5) fail("bias must be 0..0.5");
  if (!finite(deform_mm) || deform_mm < 0 || deform_mm > 10) fail("deform_mm must be 0..10");
  if (!semi_axes_mm.allFinite() || semi_axes_mm.minCoeff() < 40 || semi_axes_mm.maxCoeff() > 120) {
    fail("semi_axes_mm must be 40..120 mm each");
  }
  if (!finite(grey_mm) || grey_mm < 1.5 || grey_mm > 4) fail("grey_mm must be 1.5..4");
  if (!finite(csf_mm) || csf_mm < 0.5 || csf_mm > 4) fail("csf_mm must be 0.5..4");
  if (!(finite(white_intensity) && finite(grey_intensity) && finite(csf_intensity) &&
        white_intensity > grey_intensity && grey_intensity > csf_intensity && csf_intensity > 0)) {
    fail("intensities must satisfy white > grey > csf > 0");
  }
}

Eigen::Vector3d PhantomOptions::grid_spacing() const {
  return spacing.isZero(0) ? Vector3d::Constant(voxel_mm) : spacing;
}

double body_signed_distance(const BodyParams& body, const Eigen::Vector3d& p) {
  Vector3d g;
  const double level = body_level(body, p, &g);
  const double n = g.norm();
  if (n < 1e-12) return -body.semi_axes_mm.minCoeff();
  return level / n;
}

Eigen::Vector3d body_normal(const BodyParams& body, const Eigen::Vector3d& p) {
  Vector3d g;
  body_level(body, p, &g);
  const double n = g.norm();
  return n < 1e-12 ? Vector3d::UnitZ() : Vector3d(g / n);
}

Eigen::Vector3d project_to_body(const BodyParams& body, const Eigen::Vector3d& p) {
  const double r = p.norm();
  const Vector3d u = r > 1e-12 ? Vector3d(p / r) : Vector3d::UnitZ();
  const double rho = (1.0 + shape_eps(body, u)) / u.cwiseQuotient(body.semi_axes_mm).norm();
  return rho * u;
}

Eigen::Vector3d apply_deformation(const DeformationParams& deformation, const Eigen::Vector3d& p) {
  const DeformationParams& d = deformation;
  return d.rotation * (p - d.rotation_centre) + d.rotation_centre + d.translation + rbf_sum(d, p);
}

Eigen::Vector3d invert_deformation(const DeformationParams& deformation, const Eigen::Vector3d& x,
                                   double tolerance_mm) {
  const DeformationParams& d = deformation;
  return invert_from(d, x,
                     d.rotation_centre + d.rotation.transpose() * (x - d.translation - d.rotation_centre),
                     tolerance_mm);
}

double bias_field(const BiasParams& bias, const Eigen::Vector3d& x) {
  const BiasParams& b = bias;
  const Vector3d q = (x - b.centre).cwiseQuotient(b.scale);
  const double m[6] = {q.x(), q.y(), q.z(), q.x() * q.y(), q.y() * q.z(), q.z() * q.x()};
  double s = 0;
  for (int i = 0; i < 6; ++i) s += b.coefficients[i] * m[i];
  return 1.0 + b.amplitude * std::clamp(s, -1.0, 1.0);
}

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

Phantom make_phantom(const PhantomOptions& options) {
  const PhantomOptions& o = options;
  o.validate();
  Phantom ph;
  ph.white_intensity = o.white_intensity;
  ph.grey_intensity = o.grey_intensity;
  ph.csf_intensity = o.csf_intensity;
  const Tissue tissue{o.white_intensity, o.grey_intensity, o.csf_intensity, o.grey_mm, o.csf_mm, o.voxel_mm};

  // Body.
  {
    Rng rng(o.seed, Stream::kBody);
    ph.body.semi_axes_mm = o.semi_axes_mm;
    double sum = 0;
    for (auto& c : ph.body.shape) {
      c = rng.uniform(-1.0, 1.0);
      sum += std::abs(c);
    }
    for (auto& c : ph.body.shape) c *= kShapeAmplitude / sum;
  }
  const BodyParams& body = ph.body;

  // Deformation and bias.
  ph.deformation = make_deformation(o, body, tissue.outer());
  const DeformationParams& def = ph.deformation;
  const bool deformed = o.deform_mm > 0;
  {
    Rng rng(o.seed, Stream::kBias);
    double sum = 0;
    for (auto& c : ph.bias.coefficients) {
      c = rng.uniform(-1.0, 1.0);
      sum += std::abs(c);
    }
    for (auto& c : ph.bias.coefficients) c /= sum;
    ph.bias.amplitude = o.bias;
    ph.bias.centre = apply_deformation(def, Vector3d::Zero());
    ph.bias.scale = o.semi_axes_mm + Vector3d::Constant(o.grey_mm + o.csf_mm);
  }

  // Grooves.
  std::vector<Placed> placed;
  std::vector<int> ids;
  {
    Rng rng(o.seed, Stream::kPlacement);
    Placer placer(body, o, rng);
    placed = placer.place(&ph.placement_restarts);
    ids.resize(placed.size());
    for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i) + 1;
    placer.shuffle(ids);
    ph.sulci.resize(placed.size());
    for (std::size_t i = 0; i < placed.size(); ++i) {
      const Groove& g = placed[i].groove;
      PlantedSulcus& s = ph.sulci[ids[i] - 1];
      s.id = ids[i];
      s.centre_line_template = g.main;
      s.branch_template = g.branch;
      s.centre_line_normal_template = g.main_n;
      s.branch_normal_template = g.branch_n;
      s.centre_line_depth_mm = g.main_depth;
      s.branch_depth_mm = g.branch_depth;
      s.branch_junction = g.junction;
      s.width_mm = g.width;
      s.depth_mm = g.depth;
      s.length_mm = g.length;
      s.branch_length_mm = g.branch_length;
      for (const auto& p : g.main) s.centre_line.push_back(apply_deformation(def, p));
      for (const auto& p : g.branch) s.branch.push_back(apply_deformation(def, p));
      if (placed[i].parent >= 0) {
        PlantedSulcus& r = ph.sulci[ids[placed[i].parent] - 1];
        s.neighbours.push_back(ids[placed[i].parent]);
        s.neighbour_gap_mm.push_back(placed[i].parent_gap);
        r.neighbours.push_back(s.id);
        r.neighbour_gap_mm.push_back(placed[i].parent_gap);
      }
    }
    for (auto& s : ph.sulci) {  // neighbours ascending, gaps alongside
      std::vector<std::pair<int, double>> nb;
      for (std::size_t k = 0; k < s.neighbours.size(); ++k)
        nb.emplace_back(s.neighbours[k], s.neighbour_gap_mm[k]);
      std::sort(nb.begin(), nb.end());
      for (std::size_t k = 0; k < nb.size(); ++k) {
        s.neighbours[k] = nb[k].first;
        s.neighbour_gap_mm[k] = nb[k].second;
      }
    }
  }
  // Grooves by id, with their blades.
  std::vector<const Groove*> grooves(ph.sulci.size());
  for (std::size_t i = 0; i < placed.size(); ++i) grooves[ids[i] - 1] = &placed[i].groove;

  // Grid: rotated (and possibly mirrored) axes through the deformed body centre, covering the
  // deformed head plus three voxels.
  const HeadLayers layers{tissue, kSkullFraction * o.white_intensity, kFatFraction * o.white_intensity};
  const double extent = o.head ? layers.outer() : tissue.outer();
  const Vector3d spacing = o.grid_spacing();
  Matrix3d axes =
      Eigen::AngleAxisd(o.oblique_deg * kPi / 180.0, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  if (o.mirrored) axes.col(0) = -axes.col(0);
  const Vector3d centre_world = apply_deformation(def, Vector3d::Zero());
  Vector3d lo = Vector3d::Constant(kInf), hi = Vector3d::Constant(-kInf);
  {
    const int nt = 48, np = 96;
    for (int a = 0; a <= nt; ++a) {
      const double theta = kPi * a / nt;
      for (int b = 0; b < np; ++b) {
        const double phi = 2 * kPi * b / np;
        const Vector3d u(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
        const Vector3d s = project_to_body(body, u);
        const Vector3d x = apply_deformation(def, s + (extent + 0.5 * tissue.ramp) * body_normal(body, s));
        const Vector3d y = axes.transpose() * (x - centre_world);
        lo = lo.cwiseMin(y);
        hi = hi.cwiseMax(y);
      }
    }
  }
  lo -= 3.0 * spacing;
  hi += 3.0 * spacing;
  volume::VolumeGeometry geom;
  for (int k = 0; k < 3; ++k) geom.size[k] = static_cast<int>(std::ceil((hi[k] - lo[k]) / spacing[k])) + 1;
  const Matrix3d linear = axes * spacing.asDiagonal();
  geom.voxel_to_ras.topLeftCorner<3, 3>() = linear;
  geom.voxel_to_ras.topRightCorner<3, 1>() = centre_world + axes * lo;

  // Sample the noise-free image and the labels by pulling every voxel centre back into the
  // template frame.
  volume::Volume clean;
  clean.geometry = geom;
  clean.voxels.assign(geom.voxel_count(), 0.0f);
  ph.labels.geometry = geom;
  ph.labels.voxels.assign(geom.voxel_count(), 0.0f);
  std::vector<Eigen::AlignedBox3d> boxes(grooves.size());
  for (std::size_t g = 0; g < grooves.size(); ++g) {
    const double pad = 0.5 * grooves[g]->width + 0.5 * tissue.ramp + 0.01;
    boxes[g] = grooves[g]->blade.box;
    boxes[g].min() -= Vector3d::Constant(pad);
    boxes[g].max() += Vector3d::Constant(pad);
  }
  const double outer_cut = extent + 0.01;
  const Vector3d skip_axes =
      o.semi_axes_mm * (1.0 + kShapeAmplitude) + Vector3d::Constant(2.0 * (extent + o.deform_mm) + 3.0);
  ph.brain_mask.geometry = geom;
  ph.brain_mask.voxels.assign(geom.voxel_count(), 0.0f);
  std::vector<long long> counts(grooves.size(), 0);
  const Vector3d origin = geom.voxel_to_ras.topRightCorner<3, 1>();
  for (int k = 0; k < geom.size[2]; ++k) {
    for (int j = 0; j < geom.size[1]; ++j) {
      bool warm = false;
      Vector3d disp = Vector3d::Zero();  // x - p of the previous voxel of the row
      for (int i = 0; i < geom.size[0]; ++i) {
        const Vector3d x = origin + linear * Vector3d(i, j, k);
        if ((x - centre_world).cwiseQuotient(skip_axes).squaredNorm() > 1.0) {
          warm = false;
          continue;
        }
        Vector3d p = x;
        if (deformed) {
          p = warm ? invert_from(def, x, x - disp, 1e-4) : invert_deformation(def, x, 1e-4);
          disp = x - p;
          warm = true;
        }
        const double db = body_signed_distance(body, p);
        if (db > outer_cut) continue;
        double gmin = kInf;
        int which = -1;
        for (std::size_t g = 0; g < grooves.size(); ++g) {
          if (!boxes[g].contains(p)) continue;
          const double hw = 0.5 * grooves[g]->width;
          const double sd = soup_distance(grooves[g]->blade, p, hw + tissue.ramp) - hw;
          if (sd < gmin) {
            gmin = sd;
            which = static_cast<int>(g);
          }
        }
        const double dw = std::max(db, -gmin);
        const std::size_t q = clean.index(i, j, k);
        clean.voxels[q] = static_cast<float>(tissue.intensity(dw) + (o.head ? layers.added(db) : 0.0));
        if (db < o.grey_mm) ph.brain_mask.voxels[q] = 1.0f;
        if (which >= 0 && gmin < 0 && db < 0) {
          ph.labels.voxels[q] = static_cast<float>(which + 1);
          ++counts[which];
        }
      }
    }
  }
  for (std::size_t g = 0; g < ph.sulci.size(); ++g) ph.sulci[g].label_voxels = counts[g];

  // Ground-truth white surface and the groove patches on it.
  ph.white_surface = isosurface::marching_cubes(clean, 0.5 * (o.white_intensity + o.grey_intensity));
  {
    std::vector<Eigen::AlignedBox3d> world_boxes(grooves.size());
    for (std::size_t g = 0; g < grooves.size(); ++g) {
      Eigen::AlignedBox3d b;
      for (std::size_t s = 0; s < grooves[g]->blade.a.size(); ++s) {
        b.extend(apply_deformation(def, grooves[g]->blade.a[s]));
        b.extend(apply_deformation(def, grooves[g]->blade.b[s]));
      }
      const double pad = (0.5 * grooves[g]->width + 1.0) * (1.0 + def.lipschitz) + 1.0;
      b.min() -= Vector3d::Constant(pad);
      b.max() += Vector3d::Constant(pad);
      world_boxes[g] = b;
    }
    std::vector<Vector3d> weighted(grooves.size(), Vector3d::Zero()),
        basin_weighted(grooves.size(), Vector3d::Zero());
    std::vector<double> area(grooves.size(), 0.0), basin_area(grooves.size(), 0.0);
    const auto& m = ph.white_surface;
    for (const auto& f : m.faces) {
      const Vector3d& a = m.vertices[f[0]];
      const Vector3d& b = m.vertices[f[1]];
      const Vector3d& c = m.vertices[f[2]];
      const Vector3d x = (a + b + c) / 3.0;
      bool pulled = false;
      Vector3d p = x;
      int which = -1;
      double best = kInf;
      for (std::size_t g = 0; g < grooves.size(); ++g) {
        if (!world_boxes[g].contains(x)) continue;
        if (!pulled && deformed) p = invert_deformation(def, x, 1e-6);
        pulled = true;
        const double limit = 0.5 * grooves[g]->width + 1.0;
        const double d = soup_distance(grooves[g]->blade, p, limit + 1e-9);
        if (d <= limit && d - limit < best) {
          best = d - limit;
          which = static_cast<int>(g);
        }
      }
      if (which < 0) continue;
      const double fa = 0.5 * (b - a).cross(c - a).norm();
      basin_weighted[which] += fa * x;
      basin_area[which] += fa;
      // The concave part: on the walls or the floor (not the 1 mm band beyond the rim) and at
      // least 1 mm below the body surface (not the rounded rim and lips).
      // (best is the blade distance minus width / 2 + 1 mm.)
      if (best <= -0.5 && body_signed_distance(body, p) <= -1.0) {
        weighted[which] += fa * x;
        area[which] += fa;
      }
    }
    for (std::size_t g = 0; g < grooves.size(); ++g) {
      ph.sulci[g].area_mm2 = area[g];
      ph.sulci[g].centroid = area[g] > 0 ? Vector3d(weighted[g] / area[g]) : Vector3d::Zero();
      ph.sulci[g].basin_area_mm2 = basin_area[g];
      ph.sulci[g].basin_centroid =
          basin_area[g] > 0 ? Vector3d(basin_weighted[g] / basin_area[g]) : Vector3d::Zero();
    }
  }

  // Bias and noise.
  ph.t1 = std::move(clean);
  const bool noisy = o.noise > 0;
  if (o.bias > 0 || noisy) {
    Rng rng(o.seed, Stream::kNoise);
    const double sigma = o.noise * o.white_intensity;
    for (int k = 0; k < geom.size[2]; ++k)
      for (int j = 0; j < geom.size[1]; ++j)
        for (int i = 0; i < geom.size[0]; ++i) {
          const std::size_t q = ph.t1.index(i, j, k);
          double v = ph.t1.voxels[q];
          if (v == 0 && !o.noise_background && !o.head) continue;
          if (o.bias > 0) v *= bias_field(ph.bias, origin + linear * Vector3d(i, j, k));
          if (noisy && o.head) {
            const double re = v + sigma * rng.normal(), im = sigma * rng.normal();
            v = std::sqrt(re * re + im * im);  // Rician: a magnitude image
          } else if (noisy) {
            v += sigma * rng.normal();
          }
          ph.t1.voxels[q] = static_cast<float>(std::max(0.0, v));
        }
  }
  return ph;
}

void write_phantom(const std::filesystem::path& dir, const Phantom& phantom, const PhantomOptions& options) {
  const Phantom& ph = phantom;
  const PhantomOptions& o = options;
  volume::write_nifti(dir / "t1.nii.gz", ph.t1, volume::NiftiType::kFloat32);
  volume::write_nifti(dir / "labels.nii.gz", ph.labels, volume::NiftiType::kInt16);
  volume::write_nifti(dir / "brainmask.nii.gz", ph.brain_mask, volume::NiftiType::kUint8);
  mesh::GiftiFile surf = mesh::surface_to_gifti(ph.white_surface);
  surf.metadata["description"] =
      "brainmatch phantom: noise-free white surface (marching cubes at (white+grey)/2)";
  mesh::write_gifti(dir / "white.surf.gii", surf);

  const json deformation = deformation_json(ph.deformation);
  json dj = deformation;
  dj["format"] = "brainmatch-phantom-deformation";
  dj["version"] = 1;
  write_file_atomically(dir / "deformation.json", dj.dump(2) + "\n");

  json sulci = json::array();
  for (const auto& s : ph.sulci) {
    sulci.push_back({{"id", s.id},
                     {"width_mm", s.width_mm},
                     {"depth_mm", s.depth_mm},
                     {"length_mm", s.length_mm},
                     {"branch_length_mm", s.branch_length_mm},
                     {"centroid", v3(s.centroid)},
                     {"area_mm2", s.area_mm2},
                     {"basin_centroid", v3(s.basin_centroid)},
                     {"basin_area_mm2", s.basin_area_mm2},
                     {"neighbours", s.neighbours},
                     {"neighbour_gap_mm", s.neighbour_gap_mm},
                     {"label_voxels", s.label_voxels},
                     {"centre_line", polyline(s.centre_line)},
                     {"branch", polyline(s.branch)},
                     {"branch_junction", s.branch_junction},
                     {"centre_line_template", polyline(s.centre_line_template)},
                     {"branch_template", polyline(s.branch_template)},
                     {"centre_line_normal_template", polyline(s.centre_line_normal_template)},
                     {"branch_normal_template", polyline(s.branch_normal_template)},
                     {"centre_line_depth_mm", s.centre_line_depth_mm},
                     {"branch_depth_mm", s.branch_depth_mm}});
  }
  json j;
  j["format"] = "brainmatch-phantom-sulci";
  j["version"] = 1;
  j["brainmatch_version"] = version();
  j["frame"] =
      "centre_line, branch, centroid: world RAS mm of t1.nii.gz; *_template: template frame "
      "(world = deformation(template))";
  j["seed"] = o.seed;
  j["options"] = options_json(o);
  j["intensities"] = {{"white", ph.white_intensity},
                      {"grey", ph.grey_intensity},
                      {"csf", ph.csf_intensity},
                      {"background", 0.0}};
  j["tissue"] = {{"grey_mm", o.grey_mm}, {"csf_mm", o.csf_mm}, {"ramp_mm", o.voxel_mm}};
  if (o.head)
    j["head"] = {{"csf_mm", kHeadCsfMm},
                 {"skull_mm", kSkullMm},
                 {"muscle_mm", kMuscleMm},
                 {"fat_mm", kFatMm},
                 {"skull_intensity", kSkullFraction * o.white_intensity},
                 {"muscle_intensity", o.grey_intensity},
                 {"fat_intensity", kFatFraction * o.white_intensity},
                 {"noise", "Rician, sigma = noise x white, background included"}};
  j["brain_mask"] = "brainmask.nii.gz: body distance below grey_mm (the pial envelope)";
  j["body"] = {{"model",
                "r(u) = (1 + sum_m shape[m] M_m(u)) / |u / a|, M = (x, y, z, xy, yz, zx, x^2 - y^2, "
                "(3 z^2 - 1)/2, 3 sqrt(3) xyz)"},
               {"semi_axes_mm", v3(ph.body.semi_axes_mm)},
               {"shape", ph.body.shape}};
  j["bias"] = {{"model",
                "b(x) = 1 + amplitude clamp(sum_m c_m M_m((x - centre) / scale), -1, 1), "
                "M = (x, y, z, xy, yz, zx)"},
               {"amplitude", ph.bias.amplitude},
               {"coefficients", ph.bias.coefficients},
               {"centre", v3(ph.bias.centre)},
               {"scale", v3(ph.bias.scale)}};
  j["deformation"] = deformation;
  j["grid"] = {{"size", ph.t1.geometry.size}, {"voxel_to_ras", matrix_rows(ph.t1.geometry.voxel_to_ras)}};
  j["placement_restarts"] = ph.placement_restarts;
  j["sulci"] = sulci;
  write_file_atomically(dir / "sulci.json", j.dump(2) + "\n");
}

}  // namespace brainmatch::phantom
