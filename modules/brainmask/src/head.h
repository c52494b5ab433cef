#pragma once
// A head's brain: Colin27's brain carried onto the patient by an affine registration of its
// head, then refined by the patient's own tissues (internal to the brainmask module).
#include <Eigen/Core>
#include <future>

#include "brainmatch/brainmask/brainmask.h"
#include "morphology.h"

namespace brainmatch::brainmask::detail {

// The head template: Colin27's head and its brain.
struct Template {
  volume::Volume brain_float;  // ch2bet > 0, holes filled, as 0/1 on ch2's grid
  Box brain_box;               // its voxels' bounding box
  Eigen::Vector3d upper_centre = Eigen::Vector3d::Zero();
  volume::Volume head_work;  // ch2 on the registration grid
};

// The template of the process, read once on a thread of its own from the first call's paths
// (one per run in practice); an error reading it is thrown by get(), so an image that turns out
// to be a stripped brain never sees it.
const std::shared_future<Template>& the_template(const BrainMaskOptions& o, int threads);

// The template brain carried onto the patient grid through an affine registration of the
// template head onto the patient's head.
Bits register_prior(const volume::Volume& t1, const Bits& fg, const Template& tpl, int threads,
                    RegistrationReport* report);

// What of the prior the refinement needs before it sees intensities: its core (6 mm in) and
// the zone it may reach (15 mm out).
struct PriorZones {
  Bits core, zone;
};

PriorZones prior_zones(const volume::VolumeGeometry& g, const Bits& prior, int threads);

// The brain of a head from the carried template brain and the patient's own tissues:
// voxels brighter than CSF and darker than fat within 15 mm of the prior ("tissue"), cut
// from the scalp, muscles and dura by a 3 mm erosion; the piece that overlaps the prior's
// core most is grown back within the tissue and joined by the core's own tissue (deep grey
// matter, the ventricles' walls) and the prior's tissue connected to it; then closed by 6 mm
// (sulcal and basal CSF under the envelope; 4 mm kept 98.8 % of a moved Colin27's brain, 6 mm
// 99.3 %), holes filled (ventricles), the largest component kept.
// Nothing dark joins it, so the skull and the CSF around the brain keep it from the scalp.
// Returns the envelope; `tissue_only` gets what of it the image keeps (the envelope less its
// CSF open to the outside).
Bits refine_prior(const volume::Volume& t1, const Bits& prior, const PriorZones& zones, int threads,
                  Bits* tissue_only);

}  // namespace brainmatch::brainmask::detail
