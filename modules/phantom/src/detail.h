#pragma once
// What the phantom's source files share: the body, segment soups, grooves, their placement and
// the deformation (one file each), all in the template frame unless said otherwise.
#include <Eigen/Geometry>
#include <functional>
#include <vector>

#include "brainmatch/phantom/phantom.h"
#include "constants.h"
#include "random.h"

namespace brainmatch::phantom::detail {

// Body (body.cpp).
void shape_monomials(const Vector3d& u, double* m, Vector3d* grad);
double shape_eps(const BodyParams& body, const Vector3d& u);
double body_level(const BodyParams& body, const Vector3d& p, Vector3d* gradient);
Vector3d tangential(const Vector3d& v, const Vector3d& n);

// Segment sets with bounding-sphere chunks, for fast least distances (soup.cpp).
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

double point_segment_distance(const Vector3d& p, const Vector3d& a, const Vector3d& b);
double segment_segment_distance(const Vector3d& p1, const Vector3d& q1, const Vector3d& p2,
                                const Vector3d& q2);
double box_distance(const Eigen::AlignedBox3d& box, const Vector3d& p);
double box_box_distance(const Eigen::AlignedBox3d& x, const Eigen::AlignedBox3d& y);
double soup_distance(const Soup& s, const Vector3d& p, double stop = kInf);
double soup_soup_distance(const Soup& x, const Soup& y, double stop = kInf);

// Grooves in the template frame (grooves.cpp).
struct Groove {
  std::vector<Vector3d> main, branch, main_n, branch_n;
  std::vector<double> main_depth, branch_depth;
  int junction = -1;
  double width = 0, depth = 0, length = 0, branch_length = 0;
  Soup rim, blade;
};

void add_polyline(Soup& s, const std::vector<Vector3d>& pts);
void add_blade(Soup& s, const std::vector<Vector3d>& pts, const std::vector<Vector3d>& normals,
               const std::vector<double>& depth, double half_width);
Soup make_rim(const std::vector<Vector3d>& main, const std::vector<Vector3d>& branch);
Soup make_blade(const std::vector<Vector3d>& main, const std::vector<Vector3d>& main_n,
                const std::vector<double>& main_depth, const std::vector<Vector3d>& branch,
                const std::vector<Vector3d>& branch_n, const std::vector<double>& branch_depth, double width);
std::vector<double> arc_lengths(const std::vector<Vector3d>& pts);

struct Walk {
  std::vector<Vector3d> points;
  Vector3d end_tangent;
};

//! Walks on the body surface from `start` in `direction` for `length` mm, turning with geodesic
//! curvature `curvature(s)` (1/mm, positive: counter-clockwise seen from outside).
Walk walk_on_body(const BodyParams& body, const Vector3d& start, const Vector3d& direction, double length,
                  const std::function<double(double)>& curvature);
Vector3d rotate_about(const Vector3d& v, const Vector3d& axis, double angle);
bool away_from_poles(const BodyParams& body, const std::vector<Vector3d>& pts);

struct GrooveShape {
  double width = 0, depth = 0, length = 0;
  bool branch = false;
};

//! Draws one groove of the given shape starting at `start` heading `direction`; returns false
//! when it strays onto a pole cap or its branch folds back onto the main line.
bool draw_groove(Rng& rng, const BodyParams& body, const Vector3d& start, const Vector3d& direction,
                 const GrooveShape& shape, Groove* out);
double rim_gap_of(const Groove& x, const Groove& y, double stop = kInf);
double solid_gap_of(const Groove& x, const Groove& y, double stop = kInf);
double usable_area(const BodyParams& body);

// Placement (placer.cpp).
struct Placed {
  Groove groove;
  int cluster = -1;
  int parent = -1;  // index into the placed list, -1 for a root
  double parent_gap = 0;
};

//! Places the sulci (in placement order) and shuffles `ids` (1..n, the label of each placed
//! sulcus); `restarts` counts the placements begun again.
std::vector<Placed> place_grooves(const BodyParams& body, const PhantomOptions& o, Rng& rng, int* restarts,
                                  std::vector<int>* ids);

// Deformation (deformation.cpp).
Vector3d rbf_sum(const DeformationParams& d, const Vector3d& p);
Matrix3d rbf_jacobian(const DeformationParams& d, const Vector3d& p);
Vector3d invert_from(const DeformationParams& d, const Vector3d& x, Vector3d p, double tol);
std::vector<Vector3d> head_samples(const BodyParams& body, double outer);
DeformationParams make_deformation(const PhantomOptions& o, const BodyParams& body, double outer);

}  // namespace brainmatch::phantom::detail
