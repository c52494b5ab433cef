#pragma once
//! \file Multi-atlas label fusion on the patient surface: the votes of several atlases'
//! transfers (surface_label_votes()), each weighted per vertex by how well that atlas fits the
//! patient there after its deformation, summed, then smoothed as a single atlas's labels are.
#include <vector>

#include "brainmatch/matching/deformation.h"
#include "brainmatch/mesh/adjacency.h"
#include "brainmatch/mesh/triangle_mesh.h"
#include "brainmatch/transfer/transfer.h"

namespace brainmatch::transfer {

enum class FusionMethod {
  kMajority,  //!< each atlas's winner counts 1 (ties: the label with the larger vote share sum, then the smaller)
  kWeighted,  //!< each atlas's vote shares, times its local fit weight, summed per label
};

struct FusionOptions {
  FusionMethod method = FusionMethod::kWeighted;
  //! diffuse_label_votes() passes over the fused vote (kWeighted) before its winners are taken
  //! (SurfaceTransferOptions::parcellation_diffusion_passes)
  int diffusion_passes = 0;
  int smoothing_passes = 3;  //!< smooth_vertex_labels() passes on the fused labels
  int threads = 1;           //!< the diffusion's; the labels do not depend on it
};

//! The fused labels and, per vertex, the confidence: the share of the total (weighted) vote
//! that went to the vertex's final label (1 where every atlas voted for it alone).
struct FusedLabels {
  std::vector<int> labels;
  std::vector<float> confidence;
};

//! How well an atlas fits the patient around each patient vertex after its deformation. Per
//! vertex u: the normal agreement n(u) (the dot product of u's unit normal carried by the
//! map with the unit normal of the atlas vertex nearest map(u)) and the distance d(u) from
//! map(u) to that vertex (mm); z = normal_weight * n - distance_weight * d, averaged over a
//! patch (patch_passes rounds of 1-ring means, a diffusion over about sqrt(passes) rings), and
//! the weight is exp(z). A deformation that lays a sulcal bank onto the other bank, or leaves
//! the surfaces apart, weighs less there.
//! Chosen by leave-one-out on the five OASIS-TRT-20 subjects (4 atlases each, restricted
//! agreement before smoothing): uniform weights 0.799; normal term alone (30 passes, 2) 0.811;
//! distance alone (30 passes, 1) 0.805; both (60 passes, 2, 1) 0.813, within 0.002 over 30-100
//! passes and weights 1.5-3 / 0.5-1. Curvature agreement and the atlases' agreement with the
//! consensus helped less (<= 0.803).
struct FitOptions {
  double normal_weight = 2.0;
  double distance_weight = 1.0;  //!< per mm
  int patch_passes = 60;
  int threads = 1;  //!< vertices in parallel (0: one per core); the weights do not depend on it
};
struct FitSurface {
  const mesh::TriangleMesh& mesh;
  const std::vector<Eigen::Vector3d>& normals;
  //! The patient mesh's adjacency when the caller has it (several atlases on one patient);
  //! null: built here.
  const mesh::VertexAdjacency* adjacency = nullptr;
};
std::vector<double> local_fit(const FitSurface& patient, const matching::DeformationGraph& map,
                              const FitSurface& atlas, const FitOptions& options = {});

//! `votes[k]` is atlas k's vote on `patient`'s vertices; `weights[k]` its per-vertex fit
//! weight (empty: 1 everywhere; ignored by kMajority). InvalidInputError when the sizes do
//! not match the surface or no atlas is given. `adjacency`: `patient`'s, when the caller
//! has it (null: built here when the vote diffusion needs it).
FusedLabels fuse_surface_labels(const mesh::TriangleMesh& patient,
                                const std::vector<const LabelVotes*>& votes,
                                const std::vector<std::vector<double>>& weights,
                                const FusionOptions& options = {},
                                const mesh::VertexAdjacency* adjacency = nullptr);

}  // namespace brainmatch::transfer
