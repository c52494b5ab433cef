#pragma once
//! \file Label transfer: atlas labels sampled onto the atlas surface, carried to the patient
//! surface through the matching's map with class-consistent voting, and painted into the
//! patient's own cortical ribbon on exactly the patient's voxel grid.
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <utility>
#include <vector>

#include "brainmatch/matching/deformation.h"
#include "brainmatch/matching/nearest.h"
#include "brainmatch/mesh/adjacency.h"
#include "brainmatch/mesh/triangle_mesh.h"
#include "brainmatch/volume/volume.h"

namespace brainmatch::transfer {

//! Per-vertex labels from a label volume: the most frequent non-zero label (ties: the
//! smaller) among nearest-voxel samples along the normal from `inner_mm` below to `outer_mm`
//! above the vertex, every `step_mm` (across the cortical ribbon rather than at the vertex).
struct RibbonSampling {
  double inner_mm = -1.0;
  double outer_mm = 3.0;
  double step_mm = 0.5;
};
std::vector<int> sample_vertex_labels(const mesh::TriangleMesh& m,
                                      const std::vector<Eigen::Vector3d>& normals,
                                      const volume::Volume& labels, const RibbonSampling& sampling = {});

//! `passes` rounds of a 1-ring vote on `mesh`: each vertex takes the label most frequent
//! among itself and its neighbours (ties keep its own label, then the smaller one); every
//! round reads the previous round's labels only, so the result is independent of the order.
std::vector<int> smooth_vertex_labels(const mesh::TriangleMesh& mesh, std::vector<int> labels, int passes);
//! The same on the mesh's 1-rings when the caller has them.
std::vector<int> smooth_vertex_labels(const mesh::VertexAdjacency& adjacency, std::vector<int> labels,
                                      int passes);

//! Patient vertex labels: each patient vertex x is carried to map(x) in atlas space; its
//! `neighbours` nearest atlas vertices vote with weight 1 / (d + 0.5 mm), times
//! `other_class_weight` when their concave/convex class differs from the patient vertex's.
//! Given VertexSides, the voters of a patient vertex of a hemisphere are the nearest atlas
//! vertices of that hemisphere (or on the atlas's cut), however far the map carried it.
struct SurfaceTransferOptions {
  //! Atlas vertices voting per patient vertex. 6 keeps the thin labels of an atlas of some
  //! structures (the phantom's planted sulci: volume Dice 0.91 with 6, 0.89 with 64, the
  //! wide vote erodes them); `run_transfer` takes `parcellation_neighbours` instead for an
  //! atlas that parcellates the whole cortex (ribbon coverage >= 0.5), whose large regions
  //! gain from the wider vote (OASIS-TRT-20 restricted agreement 0.727 / 0.732 / 0.734 /
  //! 0.735 with 6 / 32 / 64 / 96, +0.7 s for 64 on 2 threads).
  int neighbours = 6;
  //! With `parcellation_voter_spacing_mm`: 32 nearest of the spread voters cover the disc that
  //! 64 of all vertices did (OASIS-TRT-20, 20 ordered pairs: restricted agreement 0.761 both,
  //! better on 8 pairs and worse on 6, none by more than 0.003; the vote 0.57 -> 0.3 s).
  int parcellation_neighbours = 32;
  //! The atlas vertices that vote: spread_voters() of them with this spacing (0: all). About
  //! every other level-0 vertex of a 1 mm marching-cubes surface at 1 mm.
  double voter_spacing_mm = 0;
  double parcellation_voter_spacing_mm = 1.0;  //!< `voter_spacing_mm` of a parcellation atlas
  double other_class_weight = 0.3;
  //! Before the winners are taken: diffuse_label_votes() passes over the vote shares (0:
  //! none). 0 for an atlas of some structures (a diffusion erodes its thin labels, as a wide
  //! vote does); `run_transfer` takes `parcellation_diffusion_passes` for a parcellation, one
  //! atlas or several (their fused vote). Measured (OASIS-TRT-20, restricted agreement): see
  //! parcellation_diffusion_passes.
  int diffusion_passes = 0;
  //! Leave-one-out fusion of four atlases, the winners of the fused vote diffused: 0 passes
  //! 0.831 / 0.842 / 0.818 / 0.827 / 0.820; 3 passes 0.833 / 0.844 / 0.819 / 0.828 / 0.820;
  //! 10 passes 0.834 / 0.845 / 0.820 / 0.828 / 0.822 (the fuse stage 0.03 -> 0.2 / 0.8 s serial).
  int parcellation_diffusion_passes = 3;
  int smoothing_passes = 3;  //!< then smooth_vertex_labels() passes on the patient surface
  int threads = 1;           //!< vertices voted in parallel (0: one per core); labels do not depend on it
};
//! The vote of transfer_surface_labels() before its smoothing: per patient vertex v, the
//! atlas labels that voted, ascending, with their share of the vertex's vote (summing to 1)
//! in labels/shares[offsets[v], offsets[v + 1]), and the winner `best` (ties: the smaller).
//! The hemisphere of each level-0 vertex (0 left, 1 right, -1 neither; hemisphere::vertex_sides)
//! of the patient and of the atlas, for a vote that keeps each hemisphere's labels on it.
struct VertexSides {
  std::vector<int> patient, atlas;
};
struct LabelVotes {
  std::vector<int> offsets;
  std::vector<int> labels;
  std::vector<double> shares;
  std::vector<int> best;
};
//! What lets surface_label_votes() skip the k-nearest search of a patient vertex whose voters
//! all carry one label, with the same result. Per atlas level-0 vertex j: `reach[j]`, the
//! distance within which its `neighbours` nearest atlas vertices lie (the largest over the
//! voter sets the vote may search: all atlas vertices, and each hemisphere's with the cut),
//! and `gap[j]`, the distance to the nearest atlas vertex of another label. When a patient
//! vertex's image x has j as its nearest voter at distance d, its k <= `neighbours` voters lie
//! within d + reach[j] of x, so within 2 d + reach[j] of j: if that is below gap[j], they all
//! carry j's label, and the vote is that label with share 1. Both are stored as float32,
//! rounded outwards (reach up, gap down).
//! With a spacing of the voters (spread_voters()), the same over the voters only: the nearest
//! voter, the k nearest voters, the nearest voter of another label; a vertex that does not vote
//! has reach and gap 0 (it is never a nearest voter).
//! The vote's k-d trees over an atlas's voters (surface_label_votes()): with the atlas's
//! hemispheres, one of each side's voters (with those of neither side, on the cut); without,
//! one of every voter. They depend on the atlas alone: built once when it is loaded (the vote
//! builds the tree of every voter itself when a patient vertex lies on neither side).
struct VoterTrees {
  std::vector<int> voters;       //!< what they were built for: the voters
  std::vector<int> atlas_sides;  //!< and the atlas's sides (empty: none)
  std::vector<int> index[3];     //!< [side]: the voters of tree[side] ([2]: every voter)
  std::unique_ptr<matching::NearestPoints> tree[3];  //!< null: none (no voter on that side)
};
//! The trees of `voters` of `atlas` by `atlas_sides` (one per vertex, or empty).
std::shared_ptr<const VoterTrees> voter_trees(const mesh::TriangleMesh& atlas, std::vector<int> voters,
                                              const std::vector<int>& atlas_sides);

struct VoteShortcut {
  int neighbours = 0;
  double voter_spacing_mm = 0;  //!< the voters it was computed for (0: all atlas vertices)
  std::vector<float> reach, gap;
  //! spread_voters() of the atlas vertices at `voter_spacing_mm`, when not 0 (the vote takes
  //! them from here instead of finding them again; empty: the vote finds them).
  std::vector<int> voters;
  //! voter_trees() of `voters` and the atlas's sides, built at load (null: the vote builds
  //! them; used only when built for the vote's voters and sides).
  std::shared_ptr<const VoterTrees> trees;
};
//! The indices (ascending) of a spread subset of `points`: greedy in index order, a point is
//! kept when no point kept before it lies closer than `spacing_mm` (every point dropped has a
//! kept one closer than that). All of them when the spacing is 0 or less. The subset is defined
//! by that rule alone (a grid of cells finds the candidates), so an atlas's stored shortcut
//! holds for the voters found again at load.
std::vector<int> spread_voters(const std::vector<Eigen::Vector3d>& points, double spacing_mm);
//! The shortcut of an atlas surface with `atlas_labels`, and with `atlas_sides` (one side per
//! vertex, or empty) as the vote will see them; `threads` as in SurfaceTransferOptions.
VoteShortcut vote_shortcut(const mesh::TriangleMesh& atlas, const std::vector<int>& atlas_labels,
                           const std::vector<int>& atlas_sides, int neighbours, int threads = 1,
                           double voter_spacing_mm = 0);
//! With `shortcut` (of this atlas, its labels and sides, neighbours >= the vote's and the
//! vote's voter spacing), the vertices it certifies skip the search; the votes are the same.
LabelVotes surface_label_votes(const mesh::TriangleMesh& patient, const std::vector<int>& patient_concave,
                               const matching::DeformationGraph& map, const mesh::TriangleMesh& atlas,
                               const std::vector<int>& atlas_concave, const std::vector<int>& atlas_labels,
                               const SurfaceTransferOptions& options = {}, const VertexSides* sides = nullptr,
                               const VoteShortcut* shortcut = nullptr);
//! `passes` rounds of 1-ring means of the vote shares on the patient surface (each round
//! reads the previous one only; a vertex's share of a label is the mean over itself and its
//! 1-ring), then the winners again (ties: the smaller label): a vertex whose own vote is
//! split follows its patch's. The same result for any thread count.
LabelVotes diffuse_label_votes(const mesh::VertexAdjacency& adjacency, const LabelVotes& votes, int passes,
                               int threads = 1);
//! smooth_vertex_labels() of surface_label_votes()' winners (after `diffusion_passes` of
//! diffuse_label_votes()).
std::vector<int> transfer_surface_labels(const mesh::TriangleMesh& patient,
                                         const std::vector<int>& patient_concave,
                                         const matching::DeformationGraph& map,
                                         const mesh::TriangleMesh& atlas,
                                         const std::vector<int>& atlas_concave,
                                         const std::vector<int>& atlas_labels,
                                         const SurfaceTransferOptions& options = {});

//! The patient label map: on the patient's grid, a voxel of the cortical ribbon (intensity
//! in [ribbon_low, ribbon_high), within `ribbon_mm` of a surface vertex, or above
//! ribbon_high but with its centre within half a voxel of the surface: a partial-volume
//! voxel the white surface passes through) takes the label of its nearest patient surface
//! vertex; every other voxel is 0. Same geometry as `t1`.
//! With `map` and `atlas_labels`, a ribbon voxel x is painted only where the atlas label
//! volume is labelled at map(x) (interpolated indicator >= gate_threshold): the surface
//! decides which label, the atlas how far its labels reach (a sulcus-only atlas leaves the
//! grey matter over the gyri unpainted).
struct PaintOptions {
  double ribbon_low = 0;   //!< e.g. the pial isovalue (background and CSF below it)
  double ribbon_high = 0;  //!< e.g. the white isovalue
  //! Real T1s (OASIS-TRT-20, manual DKT31): 27 % of the cortex voxels lie 4-6 mm and more
  //! from the white surface's vertices; restricted agreement rose 0.628 / 0.690 / 0.702 /
  //! 0.704 at 4 / 6 / 8 / 10 mm (the intensity bound keeps CSF out).
  double ribbon_mm = 8.0;
  //! With an atlas gate: paint where the trilinearly interpolated indicator of labelled
  //! atlas voxels at map(x) reaches this.
  double gate_threshold = 0.3;
  //! How far beyond the patient's brain the labels through the map reach (transfer's region
  //! for paint_volume_labels: the voxels of at least ribbon_low intensity, dilated by this).
  //! AAL labels 9.5 % of its voxels outside Colin27's brain (ch2bet), 95 % of them within 3 mm
  //! of it, 99.9 % within 5. Measured (same-brain cases, mean AAL Dice against the moved AAL
  //! map; a moved Colin27 head, labelled voxels beyond 8 mm of its true brain): 3 mm 0.948 /
  //! 0.921, 151 voxels; 5 mm 0.949 / 0.921, 314 voxels; 2 mm on the head 0.860 against 0.863.
  double volume_reach_mm = 3.0;
  //! A volume atlas decides where its labels are: a voxel of the region that the atlases do
  //! not label through the map keeps the ribbon painting's label only where an atlas voxel
  //! centre within this of map(x) is labelled (the map's error), and is 0 beyond.
  //! Measured, the default atlas (Colin27/AAL): same-brain cases, mean AAL Dice rigid / smooth
  //! against the moved AAL map, and on OASIS-02 / OASIS-04 the share of their manually labelled
  //! cortex (DKT31 voxels) that gets a label: painting everywhere (before) 0.948 / 0.921,
  //! 0.999 / 0.999; 2 mm 0.952 / 0.924, 0.993 / 0.992; 1.5 mm 0.955 / 0.927, 0.986 / 0.985;
  //! 1 mm 0.962 / 0.934, 0.974 / 0.970; 0 mm 0.970 / 0.939, 0.956 / 0.950. 2 mm: the largest
  //! same-brain gain that leaves less than 1 % of a real patient's cortex unlabelled.
  //! Since 2026-12-25, an atlas counts for the fill only where its tissue at map(x) differs
  //! from the patient's at x (unless fill_anywhere): same brain 0.956 / 0.928 -> 0.973 / 0.942
  //! (0 mm: 0.943 on the smooth case), OASIS-02 / OASIS-04 cortex 0.992 / 0.992 -> 0.972 /
  //! 0.969 (0.970 / 0.968 with the gain-only intensity map of the same day). The cortex given up is a
  //! one-voxel rim (lateral occipital, lateral orbitofrontal, inferior temporal, entorhinal) whose image
  //! lands on grey matter that AAL leaves unlabelled in Colin27 (9.3 % of its grey voxels): AAL's own extent,
  //! as a registration of the atlas would carry it.
  double volume_fill_mm = 2.0;
  //! Fill wherever an atlas labels within volume_fill_mm, whatever the tissues (transfer
  //! --fill-anywhere; the default counts an atlas only where its tissue at map(x) differs
  //! from the patient's, see paint_volume_labels).
  bool fill_anywhere = false;
  int threads = 1;  //!< slabs of the grid in parallel (0: one per core); the map does not depend on it
  //! A k-d tree of the painted surface's vertices built before, used when it holds them
  //! (NearestPoints::holds); otherwise one is built.
  std::shared_ptr<const matching::NearestPoints> surface_tree;
};
volume::Volume paint_ribbon(const volume::Volume& t1, const mesh::TriangleMesh& patient,
                            const std::vector<int>& vertex_labels, const PaintOptions& options,
                            const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& map = nullptr,
                            const volume::Volume* atlas_labels = nullptr);

//! Tissue classes of a T1 by its own two isovalues, for a volume atlas's fill
//! (PaintOptions::volume_fill_mm): kCsf below the pial isovalue (CSF and background), kGrey up
//! to the white one, kWhite from it. kUnknown: no image there.
enum TissueClass : std::uint8_t { kCsf = 0, kGrey = 1, kWhite = 2, kUnknown = 255 };
inline TissueClass tissue_class(double value, double pial, double white) {
  return value < pial ? kCsf : (value < white ? kGrey : kWhite);
}

//! One atlas as the painting sees it: its patient-to-atlas map and its label volume, and
//! optionally the atlas's tissue class at an atlas point (for the fill of a volume atlas).
struct AtlasView {
  using Map = std::function<Eigen::Vector3d(const Eigen::Vector3d&)>;
  using Tissue = std::function<TissueClass(const Eigen::Vector3d&)>;
  AtlasView() = default;
  AtlasView(Map m, const volume::Volume* l, Tissue t = {})
      : map(std::move(m)), labels(l), tissue(std::move(t)) {}
  Map map;
  const volume::Volume* labels = nullptr;
  Tissue tissue;
};
//! The voxels paint_ribbon() considers, each with its nearest surface vertex, in voxel
//! order. They depend on the T1, the surface and PaintOptions' ribbon_low, ribbon_high and
//! ribbon_mm, not on the labels: transfer finds them while the maps are fitted.
struct RibbonVoxels {
  volume::VolumeGeometry grid;       //!< the T1's
  std::size_t surface_vertices = 0;  //!< the surface's vertex count
  double low = 0, high = 0, mm = 0;  //!< the options they were found with
  std::vector<std::size_t> voxel;    //!< flat indices into the grid, ascending
  std::vector<int> vertex;           //!< the nearest surface vertex of each
};
//! The ribbon voxels of `t1` around `surface` (options.threads slabs at a time; the same list
//! for any thread count).
RibbonVoxels find_ribbon_voxels(const volume::Volume& t1, const mesh::TriangleMesh& surface,
                                const PaintOptions& options);

//! paint_ribbon() for fused labels: with `gate` non-empty, a ribbon voxel is painted only
//! where the mean over those atlases of the labelled indicator at map_k(x) reaches
//! gate_threshold (one atlas: the gate above). With `confidence`, it gets the
//! `vertex_confidence` of the vertex that painted each voxel (0 elsewhere).
volume::Volume paint_ribbon(const volume::Volume& t1, const mesh::TriangleMesh& patient,
                            const std::vector<int>& vertex_labels, const PaintOptions& options,
                            const std::vector<AtlasView>& gate, const std::vector<float>* vertex_confidence = nullptr,
                            volume::Volume* confidence = nullptr);
//! The same from the ribbon voxels found before: `ribbon` must have been found with these
//! options' ribbon_low, ribbon_high and ribbon_mm on a surface of vertex_labels.size() vertices.
volume::Volume paint_ribbon(const RibbonVoxels& ribbon, const std::vector<int>& vertex_labels,
                            const PaintOptions& options, const std::vector<AtlasView>& gate,
                            const std::vector<float>* vertex_confidence = nullptr,
                            volume::Volume* confidence = nullptr);

//! Labels that go through the dense map, not the surface (every label of a volume atlas such
//! as AAL; a surface atlas's declared deep nuclei: `volume_labels`): every voxel of the
//! patient's brain (intensity at least ribbon_low, whatever the tissue) whose image map(x)
//! lands on an atlas voxel of one of these labels (nearest voxel) takes it, over what
//! paint_ribbon wrote there. With `region` (one flag per voxel of the T1's grid) the voxels
//! of the region take them instead, whatever their intensity: a volume atlas's labels reach
//! where its own labels reach (AAL labels the CSF in and around Colin27's brain too). With
//! `atlas_extent` (a volume atlas), a voxel of the region that fewer than half of the atlases
//! label there, nor within `volume_fill_mm`, is set to 0 (and its confidence): the ribbon
//! painting does not label the white matter and CSF the atlas leaves unlabelled. With
//! `patient_tissue` (a TissueClass per voxel of the T1's grid) and the atlases' `tissue`, an
//! atlas counts for the fill only where its tissue at map(x) differs from the patient's at x:
//! where both are the same tissue the map is taken to be right there, and the atlas's choice
//! not to label it stands.
void paint_volume_labels(const volume::Volume& t1, const PaintOptions& options,
                         const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& map,
                         const volume::Volume& atlas_labels, const std::set<int>& volume_labels,
                         volume::Volume* dseg);
//! Several atlases: a voxel takes the volume label most of them carry there (ties: the
//! smaller), when at least half of the atlases do; *confidence (when given) gets that share.
void paint_volume_labels(const volume::Volume& t1, const PaintOptions& options,
                         const std::vector<AtlasView>& atlases, const std::set<int>& volume_labels,
                         volume::Volume* dseg, volume::Volume* confidence = nullptr,
                         const std::vector<std::uint8_t>* region = nullptr, bool atlas_extent = false,
                         const std::vector<TissueClass>* patient_tissue = nullptr);

//! The fraction of the ribbon voxels (as paint_ribbon selects them) that `labels`, on the
//! T1's grid, labels: near 1 for a parcellation of the whole cortex (DKT, AAL), small for
//! an atlas that labels only some structures (the phantom's planted sulci). transfer gates
//! the painting by the atlas extent only for the latter.
double ribbon_coverage(const volume::Volume& t1, const mesh::TriangleMesh& surface,
                       const volume::Volume& labels, const PaintOptions& options);

//! Dice per label value (1..max_label) between two label volumes of one grid; labels absent
//! from both give NaN.
std::vector<double> dice_per_label(const volume::Volume& a, const volume::Volume& b, int max_label);

//! One label's size on the patient (the columns of the transfer job's stats.tsv).
struct LabelStatistics {
  double volume_mm3 = 0;        //!< voxels carrying the label times the voxel volume
  double surface_area_mm2 = 0;  //!< sum of the (mixed) areas of the vertices carrying it
  //! Area-weighted mean of the vertices' mean curvature; NaN when the label has no area.
  double mean_curvature_per_mm = std::numeric_limits<double>::quiet_NaN();
};

//! Per label found in `labels` (0 skipped) or in `vertex_labels`: its statistics. The three
//! per-vertex arrays are of one surface (`vertex_area`, `mean_curvature`: curvature::Curvature's
//! `area` and `mean`).
std::map<int, LabelStatistics> label_statistics(const volume::Volume& labels,
                                                const std::vector<int>& vertex_labels,
                                                const std::vector<double>& vertex_area,
                                                const std::vector<double>& mean_curvature);

}  // namespace brainmatch::transfer
