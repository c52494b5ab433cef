#pragma once
//! \file Cortical thickness between a white and a pial surface.
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "brainmatch/mesh/triangle_mesh.h"

namespace brainmatch::matching {
class NearestPoints;
}

namespace brainmatch::morphometry {

//! FreeSurfer caps its thickness at 5 mm (mris_make_surfaces); so does this.
constexpr double kMaxThicknessMm = 5.0;

//! Closest points on a fixed triangle mesh, which must outlive it. The candidates are the
//! triangles around the `candidates` mesh vertices nearest to the query (a k-d tree of the
//! vertices), searched exactly; on a marching-cubes surface (edges shorter than a voxel) the
//! closest triangle is nearly always among them, but not always: OASIS-02's 297 k white
//! vertices against its pial surface, 4 candidates found a farther point than 8 for 194 of
//! them (by up to 0.67 mm), 3 candidates for 611. `candidates` is clamped to 1..kMaxCandidates.
class ClosestPointOnSurface {
 public:
  static constexpr int kMaxCandidates = 16;
  explicit ClosestPointOnSurface(const mesh::TriangleMesh& surface, int candidates = 4);
  //! The same with a k-d tree of the surface's vertices built before (NearestPoints::holds them).
  ClosestPointOnSurface(const mesh::TriangleMesh& surface,
                        std::shared_ptr<const matching::NearestPoints> tree, int candidates = 4);
  ~ClosestPointOnSurface();
  ClosestPointOnSurface(const ClosestPointOnSurface&) = delete;
  ClosestPointOnSurface& operator=(const ClosestPointOnSurface&) = delete;
  //! The closest point of the surface to `q`.
  Eigen::Vector3d closest(const Eigen::Vector3d& q) const;

  //! The previous query of a sequence of nearby ones (a mesh's vertices in order) and the
  //! squared distance of its last candidate vertex, which bounds the next candidates' search.
  struct Walk {
    Eigen::Vector3d q = Eigen::Vector3d::Zero();
    double last_d2 = -1;  //!< < 0: no previous query
  };
  //! The same closest point, faster along a walk (the same candidates; `walk` is updated).
  Eigen::Vector3d closest(const Eigen::Vector3d& q, Walk* walk) const;

 private:
  struct Impl;
  Impl* impl_;
};

//! The closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c);

//! Thickness (mm) at each vertex v of `from`, the symmetric closest-point distance: the mean of
//! |v - p| and |p - w|, where p is the point of `to` closest to v and w the point of `from`
//! closest to p (FreeSurfer's definition averages the two directions the same way, with its
//! white and pial vertices in correspondence). Capped at kMaxThicknessMm. `from` is the white
//! surface and `to` the pial one, or the other way round: the result is per vertex of `from`.
//! Runs on `threads` threads (0: all cores); the values do not depend on the thread count.
//! `from_tree`, when set, is a k-d tree of `from`'s vertices to use (built here otherwise).
std::vector<double> cortical_thickness(const mesh::TriangleMesh& from, const mesh::TriangleMesh& to,
                                       int threads = 0,
                                       std::shared_ptr<const matching::NearestPoints> from_tree = nullptr);

}  // namespace brainmatch::morphometry
