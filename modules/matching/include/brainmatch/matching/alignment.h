#pragma once
//! \file Global alignment of a patient surface onto an atlas surface: a similarity transform
//! (rotation, isotropic scale, translation) fitted by trimmed point-to-plane ICP with Ceres
//! and a robust loss, from several starting rotations, the winner chosen by a criterion
//! independent of the ICP residual.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <optional>
#include <vector>

namespace brainmatch::matching {

//! x -> scale * rotation * x + translation (world mm to world mm).
struct Similarity {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double scale = 1.0;
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d apply(const Eigen::Vector3d& x) const { return scale * (rotation * x) + translation; }
  Eigen::Vector3d apply_direction(const Eigen::Vector3d& n) const { return rotation * n; }
  Similarity inverse() const;
  Eigen::Matrix4d matrix() const;  //!< homogeneous 4x4
  //! The similarity of a homogeneous 4x4 (as matrix() writes it); InvalidInputError when its
  //! top-left 3x3 is not a positive scale times a rotation (within 1e-6 relative).
  static Similarity from_matrix(const Eigen::Matrix4d& m);
};

//! Options of align_surfaces().
struct AlignmentOptions {
  int samples = 2000;              //!< moving vertices used (evenly strided, deterministic)
  int max_iterations = 40;         //!< ICP iterations per start
  //! After this many iterations every start is scored, and those below prune_ratio times the
  //! best score stop there; the rest run to max_iterations. prune_ratio 0 (or prune_after >=
  //! max_iterations) runs every start to the end.
  int prune_after = 15;
  double prune_ratio = 0.5;
  double trim_fraction = 0.9;      //!< keep this fraction of the closest pairs
  double huber_mm = 1.0;           //!< robust loss scale
  double start_rotation_deg = 30;  //!< starts: identity and +-this about each axis (7 starts)
  bool fit_scale = true;           //!< similarity (true) or rigid (false)
  //! Chooses among the converged starts: larger is better. Empty: the fraction of moving
  //! samples lying within 2 mm of the fixed surface with normals agreeing (dot > 0.8).
  std::function<double(const Similarity&)> score;
  //! When set, a single ICP start from this transform instead of the mean-matching starts
  //! (a known good guess, e.g. two subjects' alignments to one atlas composed).
  std::optional<Similarity> initial;
  //! Threads for the starts (0: one per core); the result does not depend on it.
  int threads = 1;
  void validate() const;
};

//! One start's outcome, for the report.
struct AlignmentStart {
  Eigen::Vector3d start_axis_angle_deg = Eigen::Vector3d::Zero();
  Similarity transform;
  double trimmed_rms_mm = 0;
  double score = 0;
  int iterations = 0;
  bool stopped_early = false;  //!< left at prune_after iterations, its score too far behind
};

struct AlignmentResult {
  Similarity transform;  //!< moving (patient) world -> fixed (atlas) world
  std::vector<AlignmentStart> starts;
  int chosen = 0;
};

//! A surface to align: vertices (world mm) and unit outward vertex normals.
struct OrientedPoints {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;
};

//! Aligns `moving` onto `fixed` (both sampled from closed surfaces, world mm). Each start
//! matches the point means, rotates about the moving mean and scales by the ratio of RMS
//! radii, then runs ICP.
//! Throws InvalidInputError for fewer than 10 points or mismatched normals, SolverError when
//! every Ceres solve of every start fails (each summary is checked).
AlignmentResult align_surfaces(const OrientedPoints& moving, const OrientedPoints& fixed,
                               const AlignmentOptions& options = {});

//! Share of the `moving` points (every k-th, about `samples` of them) that `s` carries to
//! within 2 mm of a `fixed` point whose normal agrees with theirs (dot > 0.8): the default
//! score of align_surfaces(), and on a denser level the transfer's check that an alignment
//! did not fail. InvalidInputError for an empty surface or mismatched normals.
double surface_agreement(const OrientedPoints& moving, const OrientedPoints& fixed, const Similarity& s,
                         int samples = 5000);

}  // namespace brainmatch::matching
