#pragma once
//! \file The patient-to-atlas recipe: align the coarsest surfaces, match the sulcus graphs
//! coarse to fine, fit the deformation graph. The transfer job and the transfer tests use it.
#include <functional>
#include <vector>

#include "brainmatch/core/error.h"
#include "brainmatch/matching/alignment.h"
#include "brainmatch/matching/deformation.h"
#include "brainmatch/matching/graph_match.h"
#include "brainmatch/mesh/triangle_mesh.h"
#include "brainmatch/segmentation/segmentation.h"

namespace brainmatch::matching {

//! One side of the recipe: a segmentation and the mesh of each of its levels (finest first),
//! both owned by the caller.
struct SegmentedLevels {
  const segmentation::HierarchicalSegmentation& segmentation;
  std::vector<std::reference_wrapper<const mesh::TriangleMesh>> meshes;
};

//! Options of map_onto_atlas().
struct AtlasMapOptions {
  AlignmentOptions alignment;
  MatchOptions match;
  DeformationOptions deformation;
  //! Dense pairs of a concave patient vertex go to the atlas sulcus its sulcus matched
  //! (assign_sulcus_groups); false: by class alone.
  bool sulcus_pairs = true;
  //! Level index of the dense pairs: 2, the 20 % level with the default fractions
  //! (1, 0.5, 0.2, 0.08); the coarsest level when there are fewer levels.
  int dense_level = 2;
  //! Refuse (AlignmentFailedError, before matching) when the global alignment carries fewer
  //! than this share of the dense level's patient vertices onto the atlas surface
  //! (AtlasMap::agreement); 0: never.
  double min_agreement = 0;
};

//! The global alignment onto the atlas failed (AtlasMapOptions::min_agreement).
class AlignmentFailedError : public InvalidInputError {
 public:
  using InvalidInputError::InvalidInputError;
};

//! What map_onto_atlas() found.
struct AtlasMap {
  AlignmentResult alignment;       //!< patient coarsest level onto the atlas's
  //! surface_agreement() of the alignment on the dense level: 0.19-0.26 between different
  //! brains (the 20 ordered OASIS-TRT-20 pairs, OASIS onto Colin27), 0.07 when it failed (a brain turned 90 degrees).
  double agreement = 0;
  std::vector<GraphMatch> levels;  //!< match_hierarchy(), finest first
  DeformationGraph map;            //!< patient world -> atlas world
};

//! align_surfaces() on the coarsest levels, match_hierarchy() from that alignment, then
//! fit_deformation() on the dense level with the level-0 matches' centroids as landmarks,
//! starting from the finest level's re-fitted similarity. `stage`, when set, is called with
//! "align", "match" and "deform" as each step starts (for timers). Both sides need the same
//! number of levels and one mesh per level (InvalidInputError otherwise).
//! `aligned`, when set, is the alignment already found: align_surfaces() of the same coarsest
//! levels with `options.alignment` (the transfer runs it beside the patient's segmentation).
AtlasMap map_onto_atlas(const SegmentedLevels& patient, const SegmentedLevels& atlas,
                        const AtlasMapOptions& options = {},
                        const std::function<void(const char* stage)>& stage = {},
                        const IntensityPairs* intensity = nullptr, const AlignmentResult* aligned = nullptr);

}  // namespace brainmatch::matching
