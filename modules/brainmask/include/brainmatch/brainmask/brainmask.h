#pragma once
//! \file The front end between reading a T1 and choosing its isovalue: find the brain (a
//! skull-stripped image's foreground, or a head's brain by template registration and tissue
//! refinement), correct the bias field inside it (N4), and mask the image.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "brainmatch/volume/volume.h"

namespace brainmatch::brainmask {

//! Whether to extract the brain from a head.
enum class SkullStrip {
  kAuto,  //!< decide from the image (evidence in BrainMask::evidence)
  kYes,   //!< the image is a head: extract the brain
  kNo,    //!< the image is skull-stripped already: the brain is its foreground
};

//! "auto", "yes" or "no".
const char* skull_strip_name(SkullStrip mode);

//! Options of the front end.
struct BrainMaskOptions {
  SkullStrip skull_strip = SkullStrip::kAuto;
  //! A brain mask from elsewhere (any grid, resampled through its own header; non-zero is
  //! brain). When set it wins over the stage.
  std::filesystem::path mask_file;
  bool bias_correction = true;  //!< N4 inside the brain
  //! The head template with a known brain: Colin27 from Debian's mricron-data.
  std::filesystem::path template_head = "/usr/share/mricron/templates/ch2.nii.gz";
  std::filesystem::path template_brain = "/usr/share/mricron/templates/ch2bet.nii.gz";
  //! Throws InvalidInputError naming the bad option.
  void validate() const;
};

//! A binary mask on a grid (1 = brain).
struct Mask {
  volume::VolumeGeometry geometry;
  std::vector<std::uint8_t> inside;
  long long count() const;
  double volume_ml() const;
};

//! What the image itself says about being a head or a stripped brain.
struct HeadEvidence {
  double background_level = 0;  //!< intensity above which a voxel is foreground
  double foreground_ml = 0;     //!< the filled foreground's volume
  double foreground_share = 0;  //!< of the field of view
  //! The darkest median intensity 3..20 mm inside the foreground's border over the brightest
  //! 0..3 mm inside it: below 1 in a head (skull and CSF under the scalp), above in a brain.
  double shell_dip = 0;
  //! The brightest median 20..40 mm inside over that darkest one: a head's brain is bright
  //! again under its skull (above 1.5).
  double deep_recovery = 0;
  bool looks_like_head = false;
  std::string reason;  //!< the decision in words
};

//! The template registration of a head.
struct RegistrationReport {
  bool ran = false;
  double metric = 0;           //!< final Mattes mutual information (negative: better)
  int iterations = 0;          //!< over all levels
  double scale = 1;            //!< cube root of the affine determinant
  std::vector<double> affine;  //!< 12 numbers, patient world -> template world, row-major 3x4
  double prior_ml = 0;         //!< the template brain carried onto the patient
  double dice_with_prior = 0;  //!< of the refined mask with it
};

//! The bias-field correction.
struct BiasReport {
  bool applied = false;
  std::string skipped_because;  //!< why not, when not applied
  //! 2nd and 98th percentiles of the estimated multiplicative field over the brain (median 1);
  //! it is applied only when they differ by 10 % or more.
  double field_p2 = 1, field_p98 = 1;
};

//! Whether the image inside the brain looks like a T1-weighted brain (measured on the image
//! as read, inside the mask).
struct ContrastReport {
  double neighbour_correlation = 0;  //!< of voxel pairs along the first axis: ~0 for noise
  double flat_share = 0;             //!< voxels equal to all six neighbours: high in label maps
  long long distinct_values = 0;     //!< distinct intensities inside the brain (a label map: few)
  double edge_to_core = 0;           //!< median of the outer 2 mm over the median deeper than 8 mm
  std::vector<double> class_shares;  //!< dark, middle, bright 3-class Otsu shares
  std::string problem;               //!< empty for a T1 brain; else what it looks like, in words
};

//! Measures ContrastReport. T1 brains (Colin27, OASIS-TRT-20, phantoms) give a correlation
//! above 0.9, a flat share below 0.3 and an edge darker than the core (grey and CSF around
//! white matter); a T2-like image has a bright edge (CSF) and a small bright class.
ContrastReport assess_contrast(const volume::Volume& t1, const Mask& mask, int threads = 1);

//! What the front end found.
struct BrainMask {
  Mask mask;              //!< on the input grid
  std::string decision;   //!< "head", "stripped" or "given"
  HeadEvidence evidence;  //!< always measured
  RegistrationReport registration;
  BiasReport bias;
  ContrastReport contrast;
  double brain_ml = 0;
  //! What the image keeps: a head's mask less the CSF open to the outside (the image is then
  //! like one stripped at the pial surface); the whole mask otherwise.
  double tissue_ml = 0;
  std::vector<std::pair<std::string, double>> stage_seconds;
};

//! Finds the brain of `t1`, corrects its bias field inside it and masks it: `t1` is replaced
//! by the corrected image with every voxel outside the brain set to the background value
//! (for a head, outside the brain less its CSF open to the outside: BrainMask::tissue_ml).
//! Throws InvalidInputError for an unreadable or empty --brain-mask, or a template that is
//! missing when a head must be stripped.
//! `as_read`, when not null, receives the image as it was given (for pictures over it).
//! `on_mask`, when set, is called once on every path that returns, when the mask is decided
//! (BrainMask::decision, mask and brain_ml are final) and before the bias correction, with
//! the image as it was given, shared (nothing changes it; keeping it costs no copy): work
//! that needs only these can start there, beside N4's single-threaded fit.
using MaskReady =
    std::function<void(const std::shared_ptr<const volume::Volume>& as_read, const BrainMask& decided)>;
BrainMask prepare_brain(volume::Volume& t1, const BrainMaskOptions& options, int threads = 0,
                        volume::Volume* as_read = nullptr, const MaskReady& on_mask = {});

//! Adult brain volumes the mask may have for the image to be labelled (ml): a crop, a child,
//! a wrong voxel size or no brain at all falls outside.
constexpr double kMinBrainMl = 800, kMaxBrainMl = 2500;

//! The brain's left-right width over its front-back length (world axes, 1st to 99th percentile
//! of the mask's voxels) below which it is not both hemispheres. Whole brains measure 0.73-0.82
//! (the five OASIS-TRT-20 subjects, Colin27), the phantoms 0.84-0.86; one hemisphere about
//! half that.
constexpr double kMinWidthToLength = 0.55;

//! Left-right width over front-back length of the mask (see kMinWidthToLength); the two
//! extents in mm through `width_mm`, `length_mm` when not null. 0 for an empty mask.
double width_to_length(const Mask& mask, double* width_mm = nullptr, double* length_mm = nullptr);

//! Why the image cannot be labelled well, in words (empty when it can): not a magnitude
//! image, a brain volume outside [kMinBrainMl, kMaxBrainMl], a brain narrower than
//! kMinWidthToLength (one hemisphere, a crop), or a ContrastReport problem.
std::string labelling_problem(const BrainMask& brain);

//! The evidence alone (what `auto` decides on); the foreground it measured through
//! `foreground` when not null.
//! `on_foreground`, when set, is called with the foreground as soon as it is found (before the
//! profile is measured).
HeadEvidence measure_head_evidence(const volume::Volume& t1, Mask* foreground = nullptr, int threads = 1,
                                   const std::function<void(const Mask&)>& on_foreground = {});

//! The foreground of a skull-stripped image: voxels above the background level of the
//! smoothed image (the image itself for a zero background), holes filled, the largest component.
Mask foreground_mask(const volume::Volume& t1, double background_level);

//! Background level: the minimum plus 2.6 x (the 75th percentile of the border voxels below
//! the image's 2-class Otsu threshold minus the minimum): 4.3 sigma of Rayleigh (zero-signal
//! Rician) noise, exceeded by 1e-4 of the background; the minimum for an exact background.
double estimate_background(const volume::Volume& t1);

//! A mask file carried onto `grid` through both headers (nearest voxel at each centre).
Mask read_mask(const std::filesystem::path& path, const volume::VolumeGeometry& grid);

//! Dice overlap of two masks on the same grid.
double dice(const Mask& a, const Mask& b);

//! The mask as a uint8 volume (for writing).
volume::Volume mask_volume(const Mask& mask);

//! The voxels within `r_mm` of the mask (exact Euclidean distance between voxel centres, in
//! mm along the grid's axes), on the mask's grid; `threads` as elsewhere, the same bytes.
Mask dilate(const Mask& mask, double r_mm, int threads = 1);

}  // namespace brainmatch::brainmask
