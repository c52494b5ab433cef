#pragma once
//! \file A phantom run through the surface job exactly as the command line runs it (written
//! to a temporary NIfTI, read back), then segmented: the subject of matching and transfer tests.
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

//! `tag` names the temporary folder (unique per call within a test binary).
PhantomSubject make_phantom_subject(const phantom::PhantomOptions& options, const std::string& tag);

}  // namespace brainmatch::testing
