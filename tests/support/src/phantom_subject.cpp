#include "brainmatch/testing/phantom_subject.h"

#include <filesystem>

#include "brainmatch/testing/scratch.h"

namespace brainmatch::testing {

phantom::PhantomOptions atlas_phantom_options(std::uint64_t seed, int sulci) {
  phantom::PhantomOptions a;
  a.seed = seed;
  a.sulci = sulci;
  return a;
}

phantom::PhantomOptions deformed_patient_options(const phantom::PhantomOptions& atlas) {
  phantom::PhantomOptions p = atlas;
  p.deform_mm = 8;
  p.spacing = {1.3, 1.5, 1.8};
  p.oblique_deg = 20;
  p.noise = 0.03;
  return p;
}

PhantomSubject make_phantom_subject(const phantom::PhantomOptions& options, const std::string& tag) {
  namespace fs = std::filesystem;
  PhantomSubject s;
  s.ph = phantom::make_phantom(options);
  const fs::path dir = scratch_path("subject_" + tag);
  phantom::write_phantom(dir, s.ph, options);
  pipeline::SurfaceOptions so;
  so.quiet = true;
  s.surface = pipeline::run_surface(dir / "t1.nii.gz", so);
  fs::remove_all(dir);
  s.seg = segmentation::segment_hierarchy(s.surface.hierarchy);
  return s;
}

}  // namespace brainmatch::testing
