#pragma once
//! \file Synthetic brain-like T1 volumes with planted sulci and their full ground truth.
//!
//! The anatomy is built in a *template* frame (mm, body centred on the origin) and carried
//! into the *world* frame of the output image (NIfTI RAS+ mm) by a known smooth deformation.
//! Everything a later test compares against (centre lines, centroids, neighbours, the noise-free
//! white surface) is returned in world coordinates; the template copies are kept so the
//! deformation can be checked and inverted.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "brainmatch/mesh/triangle_mesh.h"
#include "brainmatch/volume/volume.h"

namespace brainmatch::phantom {

//! Options for make_phantom(). The anatomy (body, grooves, neighbours, deformation) depends
//! only on seed, sulci, voxel_mm, semi_axes_mm, grey_mm, csf_mm and deform_mm; the grid
//! options (spacing, oblique_deg, mirrored), noise and bias never change it.
struct PhantomOptions {
  std::uint64_t seed = 1;  //!< every random choice derives from it (std::mt19937_64 streams)
  int sulci = 12;          //!< number of planted sulci, 6..30
  //! Nominal voxel edge in mm, 0.5..2: the grid spacing unless `spacing` is set, the unit of
  //! groove widths (2..6 voxels) and the width of the partial-volume ramp (one voxel).
  double voxel_mm = 1.5;
  //! Grid spacing in mm per voxel axis (each 0.5..3) for anisotropic grids; all zero: voxel_mm.
  Eigen::Vector3d spacing = Eigen::Vector3d::Zero();
  //! Rotation of the voxel grid, in degrees (-180..180), about the fixed oblique axis
  //! (1, 2, 3)/sqrt(14) through the body centre.
  double oblique_deg = 0;
  bool mirrored = false;  //!< negate the first voxel axis (voxel-to-world determinant < 0)
  double noise = 0;       //!< additive Gaussian noise sigma as a fraction of white, 0..0.5
  //! Add the noise to the background too. Off: the background stays exactly 0, as in a
  //! skull-stripped image, so the isovalue's brain mask (value > 0) is the head.
  bool noise_background = false;
  double bias = 0;  //!< multiplicative bias field amplitude (0.1: within 1 +- 10 %), 0..0.5
  //! Grow a head around the brain: 2.5 mm more CSF (with the dura), a 6 mm skull (dark), a
  //! 3 mm muscle layer (grey's intensity) and 3 mm of fat (1.3 x white), then air; the noise
  //! is then Rician (the magnitude of complex Gaussian noise) everywhere, background included.
  bool head = false;
  //! Two hemispheres: an interhemispheric fissure along the template's mid-sagittal plane
  //! x = 0: the white surfaces lie grey_mm + max(csf_mm, voxel_mm) from the plane, the grey
  //! ribbons on them, and CSF between (at least two voxels of it, so that the pial surfaces
  //! stay apart). It separates the hemispheres completely in front of
  //! and behind |y| = 0.45 a_y and above z = -0.2 a_z; below, in the middle, a bridge (the
  //! corpus callosum and brainstem) joins them. Sulci keep clear of it.
  bool hemispheres = false;
  //! Largest displacement (mm, 0..10) of the template-to-world deformation over the head:
  //! the nonlinear part reaches half of it, the rigid part (rotation and translation) stays
  //! below the other half. 0: the world frame is the template frame.
  double deform_mm = 0;
  //! Semi-axes (mm, each 40..120) of the white-matter body along x (R), y (A), z (S).
  Eigen::Vector3d semi_axes_mm{70.0, 85.0, 60.0};
  double grey_mm = 3.0;            //!< grey ribbon thickness outside the white surface, 1.5..4
  double csf_mm = 1.0;             //!< CSF layer thickness outside the grey ribbon, 0.5..4
  double white_intensity = 110.0;  //!< tissue intensities: white > grey > csf > 0
  double grey_intensity = 70.0;
  double csf_intensity = 30.0;

  //! Throws InvalidInputError naming the first bad field.
  void validate() const;
  //! The grid spacing actually used: `spacing` if set, else voxel_mm on every axis.
  Eigen::Vector3d grid_spacing() const;
};

//! The white-matter body before the grooves are carved, in the template frame: the surface
//! { r(u) u : |u| = 1 } with r(u) = (1 + eps(u)) / sqrt(sum_k u_k^2 / a_k^2), a = semi_axes_mm,
//! eps(u) = sum_m shape[m] * M_m(u) and the monomials
//! M = (x, y, z, xy, yz, zx, x^2 - y^2, (3 z^2 - 1) / 2, 3 sqrt(3) xyz) of u = (x, y, z),
//! each bounded by 1 on the unit sphere; sum_m |shape[m]| = 0.07, so r stays within 7 % of
//! the ellipsoid's.
struct BodyParams {
  Eigen::Vector3d semi_axes_mm{70.0, 85.0, 60.0};
  std::array<double, 9> shape{};
};

//! Signed distance (mm, negative inside) from a template point to the body surface: the
//! first-order distance G / |grad G| of G(p) = k(p) / (1 + eps(p/|p|)) - 1,
//! k(p) = sqrt(sum_k p_k^2 / a_k^2); exact on the surface, within a few percent within 10 mm.
double body_signed_distance(const BodyParams& body, const Eigen::Vector3d& p);
//! Outward unit normal of the level set of G through p (the body normal on the surface).
Eigen::Vector3d body_normal(const BodyParams& body, const Eigen::Vector3d& p);
//! The body surface point in the direction of p (radial projection).
Eigen::Vector3d project_to_body(const BodyParams& body, const Eigen::Vector3d& p);

//! The known smooth map from the template frame to the world frame:
//!   x = phi(p) = R (p - c) + c + t + sum_i w_i exp(-|p - c_i|^2 / (2 sigma^2))
//! with R = rotation, c = rotation_centre, t = translation, c_i = rbf_centres[i],
//! w_i = rbf_weights[i], sigma = sigma_mm (all mm). Default-constructed: the identity.
struct DeformationParams {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d rotation_centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double sigma_mm = 30.0;
  std::vector<Eigen::Vector3d> rbf_centres;
  std::vector<Eigen::Vector3d> rbf_weights;
  double rigid_max_mm = 0;      //!< largest |R (p - c) + c + t - p| over the head (measured)
  double nonlinear_max_mm = 0;  //!< largest |sum_i w_i exp(...)| over the head (measured)
  double lipschitz = 0;         //!< largest Frobenius norm of the nonlinear part's Jacobian
};

//! phi(p): template point to world point.
Eigen::Vector3d apply_deformation(const DeformationParams& deformation, const Eigen::Vector3d& p);
//! phi^-1(x) by the fixed-point iteration p <- c + R^T (x - t - c - u(p)), u the RBF sum
//! (a contraction: lipschitz < 0.25), to `tolerance_mm`.
Eigen::Vector3d invert_deformation(const DeformationParams& deformation, const Eigen::Vector3d& x,
                                   double tolerance_mm = 1e-7);

//! One planted sulcus: a groove carved into the body along a centre line on the body surface.
//!
//! The groove is the set of template points within width_mm / 2 of its *blade*
//! { c_i - s n_i : 0 <= s <= max(0, depth_i - width_mm / 2) } over the points c_i of the centre
//! line and the branch, n_i the outward body normal at c_i and depth_i the groove depth there
//! (the floor lies depth_i below the surface; the ends and the floor are rounded). Points are
//! about 0.5 mm apart (template arc length).
struct PlantedSulcus {
  int id = 0;                                //!< 1..K, the label value
  std::vector<Eigen::Vector3d> centre_line;  //!< world RAS mm, on the white body surface
  std::vector<Eigen::Vector3d> branch;       //!< world; empty, or starts at centre_line[branch_junction]
  int branch_junction = -1;                  //!< index into centre_line, -1 without branch
  std::vector<Eigen::Vector3d> centre_line_template;  //!< the same points in the template frame
  std::vector<Eigen::Vector3d> branch_template;
  std::vector<Eigen::Vector3d> centre_line_normal_template;  //!< n_i (template)
  std::vector<Eigen::Vector3d> branch_normal_template;
  std::vector<double> centre_line_depth_mm;  //!< depth_i: depth_mm (0.4 + 0.6 sin(pi t)), t = arc fraction
  std::vector<double> branch_depth_mm;       //!< from the junction depth down to 0.4 of it at the tip
  double width_mm = 0;                       //!< groove width (2..6 nominal voxels)
  double depth_mm = 0;                       //!< largest depth of the floor below the surface (3..15)
  double length_mm = 0;                      //!< template arc length of the centre line
  double branch_length_mm = 0;
  //! Area-weighted centroid (world) of the concave part of the groove on the noise-free white
  //! surface, what a sulcus node is (the paper's concave region): the faces of
  //! Phantom::white_surface whose centroid, pulled back, lies within width_mm / 2 + 0.5 mm of
  //! the blade and at least 1 mm below the body surface (the floor and the lower walls).
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double area_mm2 = 0;  //!< area of that patch (world)
  //! The same for the sulcal basin: every face within width_mm / 2 + 1 mm of the blade (the
  //! walls up to the rim, the flat upper banks and the convex lips included).
  Eigen::Vector3d basin_centroid = Eigen::Vector3d::Zero();
  double basin_area_mm2 = 0;
  std::vector<int> neighbours;           //!< ids of the nearly touching sulci, ascending
  std::vector<double> neighbour_gap_mm;  //!< rim-to-rim gap to each neighbour (template, 4..7)
  long long label_voxels = 0;            //!< voxels carrying this id in Phantom::labels
};

//! The multiplicative bias field b(x) = 1 + amplitude * clamp(sum_m coefficients[m] * M_m(q), -1, 1)
//! with q = (x - centre) / scale componentwise (world mm), M = (x, y, z, xy, yz, zx) of q and
//! sum_m |coefficients[m]| = 1.
struct BiasParams {
  double amplitude = 0;
  std::array<double, 6> coefficients{};
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
};

//! b(x) at a world point.
double bias_field(const BiasParams& bias, const Eigen::Vector3d& x);

//! The result of make_phantom().
struct Phantom {
  //! T1-like intensities (world RAS geometry): white, grey, CSF, 0 beyond, with a one-voxel
  //! linear partial-volume ramp at each boundary, times the bias field, plus noise (clamped at 0).
  volume::Volume t1;
  volume::Volume labels;  //!< same grid: sulcus id where the groove was carved, else 0
  //! Same grid: 1 inside the brain's pial envelope (body distance below grey_mm: the cortex,
  //! white matter and the CSF of the grooves), else 0: the truth for brain masks.
  volume::Volume brain_mask;
  mesh::TriangleMesh white_surface;  //!< marching cubes of the noise-free image at (white+grey)/2
  std::vector<PlantedSulcus> sulci;  //!< sulci[i].id == i + 1
  BodyParams body;
  DeformationParams deformation;
  BiasParams bias;
  double white_intensity = 0;
  double grey_intensity = 0;
  double csf_intensity = 0;
  int placement_restarts = 0;  //!< how often groove placement started over (diagnostics)
};

//! Distance (mm, template frame) from a point to the interhemispheric fissure's blade of
//! PhantomOptions::hemispheres: the part of the plane x = 0 in front of and behind
//! |y| = 0.45 a_y or above z = -0.2 a_z.
double fissure_distance(const BodyParams& body, const Eigen::Vector3d& template_point);

//! Builds the phantom. Deterministic: the same options give the same voxels, bit for bit.
//! Throws InvalidInputError for bad options and SolverError when the sulci cannot be placed
//! with the required gaps (too many for the body).
Phantom make_phantom(const PhantomOptions& options);

//! Writes DIR/t1.nii.gz (float32), DIR/labels.nii.gz (int16), DIR/brainmask.nii.gz (uint8),
//! DIR/white.surf.gii (the noise-free white surface), DIR/sulci.json and DIR/deformation.json, each
//! atomically (fields described in modules/phantom/README.md). Same phantom and options: same bytes.
void write_phantom(const std::filesystem::path& dir, const Phantom& phantom, const PhantomOptions& options);

//! Distance (mm) from a template point to the sulcus's blade; the groove is where it is below
//! width_mm / 2.
double blade_distance(const PlantedSulcus& sulcus, const Eigen::Vector3d& template_point);

//! Rim-to-rim gap (mm, template frame) between two sulci along the body surface: the least
//! distance between their centre lines (with branches) minus the two half-widths.
double rim_gap(const PlantedSulcus& a, const PlantedSulcus& b);

}  // namespace brainmatch::phantom
