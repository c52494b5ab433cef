#pragma once
//! \file A phantom run through the surface job exactly as the command line runs it (written
//! to a temporary NIfTI, read back), then segmented: the subject of matching and transfer tests.
#include <cstdint>
#include <string>

#include "brainmatch/phantom/phantom.h"
#include "brainmatch/pipeline/surface_pipeline.h"
#include "brainmatch/segmentation/segmentation.h"

namespace brainmatch::testing {

struct PhantomSubject {
  phantom::Phantom ph;
  pipeline::SurfaceResult surface;
  segmentation::HierarchicalSegmentation seg;
};

//! The atlas phantom of matching and transfer tests (no deformation, 1.5 mm grid, K sulci).
phantom::PhantomOptions atlas_phantom_options(std::uint64_t seed, int sulci = 16);
//! The same anatomy as a patient: deformed by up to 8 mm, on a 1.3 x 1.5 x 1.8 mm grid
//! rotated by 20 degrees, with noise 0.03.
phantom::PhantomOptions deformed_patient_options(const phantom::PhantomOptions& atlas);

//! `tag` names the temporary folder (unique per call within a test binary).
PhantomSubject make_phantom_subject(const phantom::PhantomOptions& options, const std::string& tag);

}  // namespace brainmatch::testing
