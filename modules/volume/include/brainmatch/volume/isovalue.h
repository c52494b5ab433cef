#pragma once
//! \file Automatic choice of the isovalue from tissue intensities (paper, section 4).
#include <optional>
#include <string>
#include <vector>

#include "brainmatch/volume/volume.h"

namespace brainmatch::volume {

//! Which tissue boundary the surface follows.
enum class SurfaceKind { kWhite, kPial };

//! "white" or "pial", as the command line, run.json and cohort plans spell it.
const char* surface_kind_name(SurfaceKind kind);
//! The kind named "white" or "pial"; InvalidInputError for any other name.
SurfaceKind surface_kind_from_name(const std::string& name);

//! Options for choose_isovalue().
struct IsovalueOptions {
  SurfaceKind surface = SurfaceKind::kWhite;
  std::optional<double> iso;       //!< user override
  int bins = 256;                  //!< histogram bins between the 0.5th and 99.5th percentile
  double csf_fraction_max = 0.20;  //!< a 3-class lowest class below this share is CSF
  double pial_fraction = 0.5;      //!< without CSF, pial iso = this x grey-matter mean
  //! The white split ignores voxels below this x the 90th percentile of the brain voxels
  //! (white matter): CSF, partial volume at the mask's edge and background the mask took in.
  double tissue_floor = 0.4;
  void validate() const;
};

//! The tissue statistics behind the choice, for run.json and the isovalue check.
struct IsovalueChoice {
  double iso = 0;                  //!< the isovalue to extract
  double white = 0;                //!< grey/white boundary
  double pial = 0;                 //!< CSF/grey (or brain/background) boundary
  bool csf_class = false;          //!< whether a CSF class was found
  std::string method;              //!< how iso was chosen, in words
  double otsu2 = 0;                //!< 2-class Otsu threshold of all brain voxels
  double tissue_floor = 0;         //!< IsovalueOptions::tissue_floor x the 90th percentile
  std::vector<double> otsu3;       //!< 3-class Otsu thresholds (t1 < t2)
  std::vector<double> fractions3;  //!< voxel fraction of each 3-class class
  double grey_mean = 0;            //!< mean of the lower 2-class class
  double csf_mean = 0;             //!< mean of the lowest 3-class class
  double grey3_mean = 0;           //!< mean of the middle 3-class class
  double tissue_grey_mean = 0;     //!< mean of the grey class of the split above the tissue floor
  bool csf_layer = false;          //!< a CSF class darker than 0.7 x tissue_grey_mean (sets pial)
  double ribbon_floor = 0;         //!< see ribbon_floor()
  long long brain_voxels = 0;
};

//! InvalidInputError naming --iso when `iso` lies below every voxel of `image` (the surface
//! would be the image's box) or at or above every voxel (no surface).
void check_given_isovalue(const Volume& image, double iso);

//! Chooses the isovalue.
//!
//! Brain voxels: value > 0 in `original`, eroded once (6-neighbourhood) so the smoothed
//! brain/background edge does not mimic a CSF class. Intensities are taken from `smoothed`
//! and binned (values beyond the percentiles go to the end bins). white = the 2-class Otsu
//! threshold. A CSF class exists when the lowest class of the 3-class Otsu split holds less
//! than csf_fraction_max of the brain voxels (it sets ribbon_floor()); a CSF layer when that
//! class's mean is also under 0.7 x the grey mean G (the mean of the grey class of the split
//! above the tissue floor). pial = half-way between G and the CSF mean with a CSF layer, else
//! pial_fraction x G: the grey matter's edge with the zero beyond the brain mask. Measured on Colin27 and five
//! OASIS-TRT-20 subjects (docs/isovalue.md).
IsovalueChoice choose_isovalue(const Volume& original, const Volume& smoothed,
                               const IsovalueOptions& options = {});

//! The lowest intensity the label painting admits into the cortical ribbon: half the lower
//! 3-class threshold with a CSF class, else half of pial_fraction x the grey mean: the values
//! the painting was tuned with on the OASIS pairs, kept when the pial isovalue changed.
inline double ribbon_floor(const IsovalueChoice& c) { return c.ribbon_floor; }

//! Otsu thresholds splitting a histogram into `classes` classes (2 or 3), as bin indices k
//! (bins [0, k) form the lower class); exhaustive search, first maximum wins.
std::vector<int> otsu_split(const std::vector<double>& counts, const std::vector<double>& centres,
                            int classes);

}  // namespace brainmatch::volume
