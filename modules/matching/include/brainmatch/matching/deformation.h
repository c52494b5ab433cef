#pragma once
//! \file A smooth non-rigid map between patient and atlas world coordinates: an embedded
//! deformation graph (Sumner, Schmid and Pauly 2007) fitted by Levenberg-Marquardt (the
//! module's own solver for this one structure, src/graph_solver.h; Ceres's steps, 3.4 times
//! faster).
#include <Eigen/Core>
#include <functional>
#include <memory>
#include <vector>

#include "brainmatch/curvature/curvature.h"
#include "brainmatch/matching/alignment.h"
#include "brainmatch/matching/graph_match.h"
#include "brainmatch/matching/nearest.h"
#include "brainmatch/mesh/triangle_mesh.h"

namespace brainmatch::matching {

//! What fit_deformation()'s intensity pairs did: pairs in the last iteration (0: none), the
//! linear map of patient intensities onto the atlas's (atlas = gain * patient, the same mean;
//! with DeformationOptions::intensity_offset, + bias, the same mean and spread) and the
//! median atlas gradient G that scales their residuals.
struct IntensityFit {
  int pairs = 0;
  int iterations = 0;
  double gain = 1;
  double bias = 0;
  double gradient_scale = 0;
  //! The smooth intensity ratio m (DeformationOptions::ratio_spacing_mm) at the voxels of the
  //! last iteration: its lowest and highest value (1 and 1 when off).
  double ratio_low = 1;
  double ratio_high = 1;
};

//! x -> sum_k w_k(y) [A_k (y - g_k) + g_k + t_k], y = pre(x) (the global similarity), over
//! the `neighbours` nearest graph nodes g_k of y, w_k = (1 - d_k / d_max)^2 normalised, d_max
//! the distance to the next nearest node.
class DeformationGraph {
 public:
  DeformationGraph() = default;
  DeformationGraph(Similarity pre, std::vector<Eigen::Vector3d> nodes, int neighbours);

  Eigen::Vector3d apply(const Eigen::Vector3d& x) const;
  const Similarity& pre() const { return pre_; }
  const std::vector<Eigen::Vector3d>& nodes() const { return *nodes_; }
  std::vector<Eigen::Matrix3d>& affine() { return affine_; }
  std::vector<Eigen::Vector3d>& translation() { return translation_; }
  const std::vector<Eigen::Matrix3d>& affine() const { return affine_; }
  const std::vector<Eigen::Vector3d>& translation() const { return translation_; }
  //! Nearest nodes of y (pre-aligned point) and their weights, as apply() uses them.
  void influence(const Eigen::Vector3d& y, std::vector<int>* idx, std::vector<double>* w) const;
  //! The image of y (pre-aligned point) under the nodes `idx` with weights `w` (influence()'s).
  Eigen::Vector3d carry(const Eigen::Vector3d& y, const std::vector<int>& idx,
                        const std::vector<double>& w) const;
  int neighbours() const { return neighbours_; }
  //! Largest |apply(x) - pre(x)| over the nodes: the non-rigid part's size.
  double largest_displacement() const;
  //! The offset along the normals between the carried surface and the target that the fit
  //! kept (DeformationOptions::keep_surface_offset; positive: the carried surface lies on the
  //! normals' side), mm.
  double surface_offset() const { return surface_offset_; }
  void set_surface_offset(double mm) { surface_offset_ = mm; }
  const IntensityFit& intensity_fit() const { return intensity_fit_; }
  void set_intensity_fit(const IntensityFit& f) { intensity_fit_ = f; }

 private:
  Similarity pre_;
  // Node positions and their k-d tree, shared by copies (the tree points into the vector).
  std::shared_ptr<const std::vector<Eigen::Vector3d>> nodes_ =
      std::make_shared<const std::vector<Eigen::Vector3d>>();
  std::shared_ptr<const NearestPoints> tree_;
  std::vector<Eigen::Matrix3d> affine_;
  std::vector<Eigen::Vector3d> translation_;
  int neighbours_ = 4;
  double surface_offset_ = 0;
  IntensityFit intensity_fit_;
};

//! Options of fit_deformation().
struct DeformationOptions {
  //! Graph nodes: a greedy spacing-sampling of the moving points. 8 mm, measured (2026-12-22):
  //! OASIS-TRT-20's 20 pairs 0.761 -> 0.763 (13 up, 6 down, worst 0.720 -> 0.713), leave-one-out
  //! fusion 0.826 -> 0.830 (none lower), same brain smooth 0.932 -> 0.944 but rigid 0.974 ->
  //! 0.970, the deformation 0.56 -> 0.80 s per atlas of a fusion; not taken while five atlases
  //! are just within 15 s.
  double node_spacing_mm = 12.0;
  //! Nodes that carry each point (blended by (1 - d / d_next)^2), and each node's neighbours in
  //! the smoothness term. 6 (it was 4), measured 2026-12-25: same brain (default atlas, mean AAL
  //! Dice / agreement where both label) rigid 0.978 / 0.991 -> 0.984 / 0.994 (map error median
  //! 0.08 -> 0.06 mm), smooth 0.945 / 0.975 -> 0.953 / 0.978 (0.37 -> 0.32 mm, 90th percentile
  //! 0.97 -> 0.78); OASIS-TRT-20 20 ordered pairs 0.766 -> 0.770 (15 up, 5 down by at most
  //! 0.006; worst 0.723 -> 0.727), leave-one-out fusion 0.836 / 0.847 / 0.823 / 0.829 / 0.822
  //! -> 0.832 / 0.847 / 0.824 / 0.833 / 0.825, its margin over the voxel vote of the same four
  //! single transfers +0.018 / +0.019 / +0.029 / +0.018 / +0.022 (smallest +0.012 before); the
  //! deformation stage 1.04 -> 1.26 s (OASIS-02 onto oasis-01, wall 6.16 -> 6.41 s, medians of 5
  //! interleaved). On the smooth case's map error alone (median): rigidity 0.5 / 0.25 0.375 /
  //! 0.376 mm, smoothness 0.5 0.361, node spacing 10 mm 0.362 (90th percentile 1.09), intensity
  //! weight 3 0.358, against 0.373 with the defaults of the time and 0.321 with 6 nodes.
  int neighbours = 6;
  //! Correspondence updates. OASIS-TRT-20 restricted agreement 0.718 with 5, 0.716 with 3
  //! (the deformation stage takes ~40 % less time).
  int outer_iterations = 3;
  //! Dense moving points per iteration (strided). OASIS-TRT-20 (DKT31), restricted
  //! agreement: 3000 samples of weight 1: 0.702; 15000 of weight 0.2 (the same total, so the
  //! same balance against the regularisers, less noise): 0.718; 15000 of weight 1: 0.720
  //! but twice the phantom's map error.
  //! 30000 (measured 2026-12-22): 20 pairs 0.761 -> 0.763, fusion 0.826 -> 0.829, same brain
  //! smooth 0.932 -> 0.942, at twice the deformation's time.
  int samples = 15000;
  double rigidity_weight = 1.0;  //!< A_k near a rotation
  //! Neighbouring nodes agree. 1 since the intensity pairs (it was 3): the same-brain smooth
  //! case 0.965 with 1.5, 0.969 with 1 (intensity weight 2, 80000 voxels; 0.956 with weight 3,
  //! intensity weight 1 and 40000 voxels); see intensity_iterations.
  double smoothness_weight = 1.0;
  //! Per landmark pair (matched sulcus centroids, point-to-point; 0: none, the matching then
  //! steers the map through the sulcus groups alone). 0 since the surface offset is kept:
  //! OASIS-TRT-20, all 20 ordered pairs, restricted agreement 0.7569 with 3 -> 0.7609 with 0
  //! (worst pair 0.711 -> 0.720); Colin27 moved rigidly (default atlas): agreement 0.966 ->
  //! 0.974, map error median 0.45 -> 0.33 mm. A centroid depends on where each segmentation
  //! ends a sulcus, so a pair of them is a few mm off even on the same brain.
  double landmark_weight = 0.0;
  double dense_weight = 0.2;       //!< per dense pair (point-to-plane to the same-class nearest point)
  //! Per reverse pair: a fixed point (strided, `samples` of them) and the moving point of
  //! its group (else of its class) whose current image is nearest it, point-to-plane at the
  //! fixed point (0: off). OASIS-TRT-20 (DKT31), with sulcus groups: restricted agreement
  //! 0.7245 -> 0.7275 and mean Dice 0.632 -> 0.640 with 0.2 (0.7265 when the reverse pairs
  //! ignore the groups); without groups 0.719 -> 0.724 earlier.
  double reverse_weight = 0.2;
  //! Pairs only between points whose normals (the moving one turned by the pre-alignment)
  //! make a cosine of at least this: the nearest of the `facing_candidates` nearest points
  //! that faces the same way, so a point does not pair across a sulcus with the opposite
  //! bank (-1: off, the nearest point of the class). OASIS-TRT-20 (DKT31), all 20 ordered
  //! pairs, restricted agreement: 0.739 off, 0.758 with 0.5 (better on every pair, by
  //! 0.006-0.029); Colin27 moved by a smooth map (the default atlas): agreement where both
  //! label 0.915 -> 0.924, map error median 1.55 -> 1.42 mm.
  double min_normal_cos = 0.5;
  int facing_candidates = 8;
  //! The point-to-plane pairs keep one offset along the normals, shared by all of them and
  //! estimated with the map (within +-max_surface_offset_mm), instead of closing it: where
  //! an image's isovalue puts its surface in the partial-volume layer (noise, contrast,
  //! bias) is not anatomy, and closing the offset bends the map everywhere (Colin27 moved
  //! rigidly: its white surface lies 0.34 mm outside the atlas's, median).
  bool keep_surface_offset = true;
  double max_surface_offset_mm = 1.0;
  double huber_mm = 1.5;
  double max_pair_mm = 10.0;  //!< dense pairs farther than this are dropped
  //! Intensity pairs (fit_deformation's `intensity`): after the outer_iterations of surface
  //! pairs, this many more with the intensity pairs beside the last surface pairs (which are
  //! not re-paired: the same labels to 0.001 and 0.11 s less on OASIS-02) (0: none). Point-to-plane
  //! pairs fix the map across the surface only; the image's edges in every direction (the
  //! pial boundary, the ventricles, the deep nuclei, the folds' walls) fix it along the
  //! surface too. Measured 2026-12-24 (default atlas, same brain: agreement where both label;
  //! OASIS-TRT-20: restricted agreement, 20 ordered pairs and leave-one-out fusion):
  //! - none (surface pairs only, smoothness 3): rigid 0.974, smooth 0.932, 20 pairs 0.761
  //!   (worst 0.720), fusion 0.826 / 0.845 / 0.817 / 0.829 / 0.811;
  //! - 3 of weight 2, smoothness 1, 80000 voxels (the default): rigid 0.984 (map error median
  //!   0.33 -> 0.19 mm), smooth 0.969 (1.24 -> 0.46 mm), 20 pairs 0.761 (worst 0.719),
  //!   fusion 0.831 / 0.842 / 0.818 / 0.827 / 0.819 (with the sampler's own trilinear
  //!   arithmetic before it used volume::interpolate_voxel, and the surface re-paired in the
  //!   intensity iterations: 0.763 and 0.835 / 0.844 / 0.819 / 0.829 / 0.820, so differences
  //!   of 0.003 here are rounding);
  //! - weight 3: same brain 0.984 / 0.970, 20 pairs 0.761 (18 of 20 lower than weight 2);
  //!   4 iterations of weight 2: 0.985 / 0.970, 20 pairs lower on 15 of 19;
  //! - 2 surface iterations before 3 intensity ones: 0.985 / 0.970 but 20 pairs 0.757;
  //! - weight 1 with smoothness 3 and 40000 voxels: 0.985 / 0.956.
  //! Curvature pairs (the smoothed mean curvature matched along its surface gradient) were
  //! measured before these and lost: rigid 0.974 -> 0.958, smooth 0.932 -> 0.927 (weight 0.2;
  //! the two sides' curvatures correlate 0.91 at the true map, too noisy for sub-mm steps).
  int intensity_iterations = 3;
  //! Per intensity pair: the carried patient voxel is pulled along the atlas image's
  //! gradient to where the atlas intensity, linearised, equals the patient's (the residual
  //! in mm at the median gradient, so that it counts like a point-to-plane pair).
  double intensity_weight = 2.0;
  double max_intensity_step_mm = 2.0;  //!< farther targets are dropped
  //! The images' smooth intensity ratio (0 mm: none, the linear map alone): each image's
  //! bias-field correction (N4) leaves its own slow residue, so after the linear map the atlas
  //! intensity is m(y) (gain I_p + bias) with m near 1 and smooth, not 1. m is trilinear on a
  //! grid of this spacing over the voxels, fitted at every intensity iteration by robust least
  //! squares (Huber at 1.345 robust sigmas, 3 rounds) against a membrane energy
  //! (ratio_smoothness per grid edge, the data being intensities over their mean) at the
  //! voxels' current images. Measured 2026-12-25 (default atlas; agreement where both label,
  //! map error median): Colin27 moved rigidly 0.985 -> 0.989, 0.19 -> 0.12 mm; by a smooth map
  //! 0.970 -> 0.973, 0.46 -> 0.39 mm (a 30 mm grid 0.395 mm); OASIS-TRT-20's 20 ordered pairs
  //! 0.763 -> 0.766, higher on all 20; leave-one-out fusion higher on all 5 (mean 0.829 ->
  //! 0.831). See modules/matching/README.md for what else was tried.
  double ratio_spacing_mm = 20.0;
  double ratio_smoothness = 10.0;
  //! The linear intensity map with an offset (atlas = gain * patient + bias, the same mean and
  //! spread) instead of a gain alone (the same mean, bias 0). Both images are zero outside
  //! their brains, no signal on either side, and the offset pulled the brain's edge inward:
  //! on the smooth same-brain case (bias 4.6 on a brain median near 90) the map's error along
  //! the brain's outward normal in the first mm outside it was -0.154 mm mean with the offset,
  //! -0.050 without. Measured 2026-12-25 (default atlas; mean AAL Dice, map error median): rigid
  //! 0.973 -> 0.978, smooth 0.942 -> 0.945, 0.394 -> 0.373 mm (90th percentile 1.007 -> 0.975);
  //! OASIS-TRT-20's 20 ordered pairs the same mean (0.766; 16 pairs the same to the third
  //! decimal, 2 up and 2 down by 0.001). Off by default.
  bool intensity_offset = false;
  //! A solve stops when an iteration lowers the cost by less than this fraction.
  double function_tolerance = 1e-4;
  void validate() const;
};

//! The image side of fit_deformation()'s intensity pairs: patient points (world mm, near
//! tissue boundaries), the patient's intensity there, and the atlas image (its value and
//! world gradient at a world point; false outside it). The patient's intensities are put on
//! the atlas's scale at the start of the intensity iterations by the linear map that matches
//! the two sides' means and spreads.
struct IntensityPairs {
  std::vector<Eigen::Vector3d> points;
  std::vector<double> values;
  std::function<bool(const Eigen::Vector3d& x, double* value, Eigen::Vector3d* gradient)> atlas;
};

//! The class a point pairs within: convex (Kdir . n <= 0) or concave.
enum class PointClass { kConvex = 0, kConcave = 1 };

//! A surface with a class per point, for class-consistent pairs.
struct ClassedPoints {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;
  std::vector<PointClass> cls;
  //! Optional (empty, or one per point on both sides): a correspondence group, -1 none (see
  //! assign_sulcus_groups). A point of a group pairs with the nearest point of the same group
  //! on the other side when one lies within max_pair_mm, else with the nearest of its class.
  std::vector<int> group;
};

//! Sulcus-consistent pairs: a concave moving (patient) vertex in a sulcus that `match` paired
//! gets the paired atlas sulcus id as its group; a concave fixed (atlas) vertex gets its own
//! sulcus id; every other vertex -1. The sulcus arrays are per vertex of the two point sets
//! (one level's `LevelSegmentation::sulcus`), `match` that level's GraphMatch.
void assign_sulcus_groups(const std::vector<int>& patient_sulcus, const std::vector<int>& atlas_sulcus,
                          const GraphMatch& match, ClassedPoints* moving, ClassedPoints* fixed);

//! 1 for concave vertices (Kdir . n > 0), 0 for convex ones.
std::vector<int> concave_flags(const curvature::Curvature& c);
//! A mesh's vertices with their curvature normals and concave/convex classes.
ClassedPoints classed_points(const mesh::TriangleMesh& m, const curvature::Curvature& c);

//! Fits the graph that carries `moving` onto `fixed`: landmark pairs (moving point -> fixed
//! point, e.g. matched sulcus centroids) plus dense point-to-plane pairs from each moving
//! sample to the nearest fixed point of its own class, re-paired each outer iteration.
//! Throws SolverError when a solve diverges (a non-finite cost).
DeformationGraph fit_deformation(const ClassedPoints& moving, const ClassedPoints& fixed,
                                 const Similarity& pre,
                                 const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& landmarks,
                                 const DeformationOptions& options = {},
                                 const IntensityPairs* intensity = nullptr);

}  // namespace brainmatch::matching
