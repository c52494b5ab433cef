#pragma once
//! \file The atlas and transfer jobs: `brainmatch atlas build` stores what the matcher needs;
//! `brainmatch transfer PATIENT --atlas DIR -o OUT` segments the patient, matches its sulcus
//! graphs to the atlas's coarse to fine, fits the non-rigid map and transfers the labels.
#include <filesystem>
#include <limits>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "brainmatch/core/colour.h"
#include "brainmatch/core/png.h"
#include "brainmatch/matching/alignment.h"
#include "brainmatch/matching/deformation.h"
#include "brainmatch/matching/graph_match.h"
#include "brainmatch/pipeline/segment_pipeline.h"
#include "brainmatch/transfer/fusion.h"
#include "brainmatch/transfer/transfer.h"
#include "brainmatch/volume/sample.h"
#include "brainmatch/volume/smooth.h"

namespace brainmatch::pipeline {

constexpr int kAtlasFormatVersion = 2;  // 2: BIDS-derivatives file names (output_names.h)

//! One row of a look-up table (BIDS dseg.tsv: index, name, color "#rrggbb").
struct LutEntry {
  int index = 0;
  std::string name;
  Rgb rgb{0, 0, 0};
};

//! Reads a TSV look-up table with columns `index` and `name` (and optionally `color` as
//! #rrggbb), or the whitespace-separated "index name [code]" lists of mricron (.nii.txt).
//! Colours missing: label_colour(index). InvalidInputError naming the file on bad rows.
std::vector<LutEntry> read_lut(const std::filesystem::path& path);
std::string lut_to_tsv(const std::vector<LutEntry>& lut);

struct AtlasBuildOptions {
  SegmentJobOptions segment;
  transfer::RibbonSampling sampling;
  //! Labels that are not cortical (deep nuclei): `transfer` carries them through the dense
  //! map (transfer::paint_volume_labels) instead of the surface. Each must be in the LUT.
  std::vector<int> volume_labels;
  //! What the labels are. kVolume: a volume atlas (AAL: its cortical labels fill the cortex
  //! and reach into the white matter), every label goes through the dense map. kSurface: a
  //! surface-protocol atlas (DKT: labels on the cortical ribbon only), painted into the
  //! patient's ribbon, only `volume_labels` through the map. kAuto: kVolume when at least
  //! kVolumeAtlasInteriorShare of the labelled voxels are interior (every voxel within 2 mm
  //! along each axis labelled too), which a ribbon 2-4 mm thick never is.
  enum class LabelKind { kAuto, kVolume, kSurface };
  LabelKind label_kind = LabelKind::kAuto;
  //! The name of the label set, the `atlas-` entity of the labels transfer writes (letters and
  //! digits); empty: from the LUT's file name ("aal.nii.txt" -> "aal", "dkt31.tsv" -> "dkt31").
  std::string label_set;
};

//! AtlasBuildOptions::label_set, or the default from the LUT's file name.
std::string atlas_label_set(const std::string& given, const std::filesystem::path& lut);

//! Measured: AAL on Colin27 0.659, the five OASIS-TRT-20 DKT31 maps 0.000.
inline constexpr double kVolumeAtlasInteriorShare = 0.2;

//! The share of the labelled voxels of `labels` whose box of +-2 mm (per axis, at least one
//! voxel) is labelled throughout.
double label_interior_share(const volume::Volume& labels);

//! Builds ATLASDIR: the segment outputs of the atlas T1, labels.nii.gz (the label volume on
//! its own grid), lut.tsv, label/level-0.atlas.label.gii (per-vertex labels sampled across
//! the ribbon) and manifest.json (format version, options, input CRC-32s, brainmatch
//! version). The label volume must share the T1's grid (InvalidInputError otherwise).
void build_atlas(const std::filesystem::path& t1, const std::filesystem::path& labels,
                 const std::filesystem::path& lut, const std::filesystem::path& out,
                 const AtlasBuildOptions& o, const std::string& command_line);

//! A loaded atlas. Curvature is recomputed from the stored surfaces (deterministic).
struct Atlas {
  std::filesystem::path dir;
  std::vector<mesh::TriangleMesh> meshes;               //!< per level
  segmentation::HierarchicalSegmentation segmentation;  //!< curvature and nodes per level
  std::vector<int> vertex_labels;                       //!< level 0
  volume::Volume labels;
  std::vector<LutEntry> lut;
  double ribbon_coverage = 1.0;  //!< manifest: share of the atlas ribbon its labels cover
  std::set<int> volume_labels;   //!< manifest: labels painted through the dense map
  std::string label_kind = "surface";  //!< manifest: "volume" or "surface" (AtlasBuildOptions::LabelKind)
  std::string label_set;               //!< manifest: the `atlas-` entity of the transferred labels
  //! manifest: the atlas's mid-sagittal plane, and the hemisphere of each level-0 vertex
  //! (hemisphere::vertex_sides); empty for an atlas built before the hemisphere split.
  hemisphere::Plane midsagittal;
  std::vector<int> vertex_side;
  //! What lets the vote skip most vertices' search (empty in an atlas built before it).
  transfer::VoteShortcut vote_shortcut;
  //! The atlas T1 as its surfaces were drawn from (bias-corrected, zero outside the brain),
  //! for the deformation's intensity pairs; empty in an atlas built before it was stored.
  volume::Volume brain_image;
  //! brain_image smoothed as the transfer smooths the patient, ready to sample
  //! (prepare_atlas_image(); null: map_one_atlas smooths it itself).
  std::shared_ptr<const volume::GradientSampler> image;
  //! run.json: the isovalues of the atlas's smoothed brain image between CSF and grey matter
  //! and between grey and white matter (NaN in an atlas whose run.json lacks them): its tissue
  //! classes for the fill of a volume atlas (transfer::paint_volume_labels).
  double pial_isovalue = std::numeric_limits<double>::quiet_NaN();
  double white_isovalue = std::numeric_limits<double>::quiet_NaN();
};

//! Smooths the atlas's brain image (when it has one) into Atlas::image and releases the
//! unsmoothed copy.
void prepare_atlas_image(Atlas* atlas, const volume::SmoothOptions& smooth);

//! Loads ATLASDIR; a missing file or another format version is an InvalidInputError naming
//! the file and what to do.
Atlas load_atlas(const std::filesystem::path& dir);

struct TransferOptions {
  SegmentJobOptions segment;
  matching::AlignmentOptions alignment;
  matching::MatchOptions match;
  matching::DeformationOptions deformation;
  //! Dense pairs of a concave patient vertex go to the atlas sulcus its sulcus matched, at
  //! the level the dense pairs use (matching::assign_sulcus_groups); false: by class alone.
  bool sulcus_pairs = true;
  transfer::SurfaceTransferOptions surface;
  transfer::PaintOptions paint;  //!< ribbon bounds are set from the patient's isovalues
  //! Several atlases: how their votes are fused (smoothing_passes comes from `surface`).
  transfer::FusionOptions fusion;
  transfer::FitOptions fit;  //!< the local fit weights of kWeighted fusion
  //! The patient's side of the intensity pairs (DeformationOptions::intensity_iterations):
  //! about this many of the brain voxels whose smoothed-image gradient is among the steepest
  //! `intensity_voxel_share`.
  //! 80000: the same-brain smooth case 0.966 -> 0.969 against 40000 (weight 2 and 3 iterations
  //! with 80000; 40000 measured with weight 3 and 3 iterations, 0.967 with 4).
  int intensity_voxels = 80000;
  double intensity_voxel_share = 0.4;
};

//! Below this AtlasMap::agreement the global alignment failed: the transfer is refused (a
//! warning with --force). Measured: 0.195-0.262 on the 20 ordered OASIS-TRT-20 pairs, 0.19-0.22 OASIS onto Colin27,
//! 0.06-0.08 for a brain whose header turns it by 90 or 180 degrees.
inline constexpr double kMinAlignmentAgreement = 0.12;

//! One atlas's part of a transfer.
struct AtlasTransfer {
  matching::AlignmentResult alignment;
  double alignment_agreement = 0;  //!< matching::AtlasMap::agreement
  bool hemisphere_vote = false;    //!< the vote kept each hemisphere's labels on it (the atlas has its plane)
  bool atlas_image = false;        //!< the atlas stores its brain image (the intensity pairs could run)
  std::vector<matching::GraphMatch> levels;
  matching::DeformationGraph map;
  transfer::LabelVotes votes;  //!< its vote on the patient's level 0
  std::vector<double> fit;     //!< its local fit weight per patient level-0 vertex (fusion)
  std::vector<std::pair<std::string, double>> stage_seconds;
};

struct TransferResult {
  SegmentResult patient;
  std::vector<AtlasTransfer> atlases;  //!< in the order given
  std::vector<int> vertex_labels;      //!< patient level 0 (fused when several atlases)
  std::vector<float> vertex_confidence;  //!< transfer::FusedLabels::confidence
  volume::Volume dseg;                 //!< on the patient's grid
  volume::Volume confidence;           //!< per voxel of dseg: the confidence of its label (0 unlabelled)
  RgbImage label_slices;               //!< dseg over five slices per axis of the T1 (when pictures are on)
  RgbImage confidence_slices;          //!< several atlases: the confidence over the same slices
  bool gated = false;                  //!< painting limited to the atlas label extent
  bool volume_atlas =
      false;  //!< every atlas a volume atlas: its extent decides (PaintOptions::volume_fill_mm)
  //! The volume atlas's fill asked the tissues (PaintOptions::fill_anywhere off and every
  //! atlas records its isovalues; transfer::paint_volume_labels).
  bool fill_by_tissue = false;
  //! >= 0: the patient's segment files (all but run.json) were written into run_transfer's
  //! `out_dir` beside the atlas maps, in that many seconds; write_transfer_outputs() then
  //! writes the rest.
  double segment_files_seconds = -1;
  //! Computed beside the maps with the patient's files (empty otherwise; the output writing
  //! then computes them): level 0's depth below its convex hull, and the nearest level-0
  //! vertex of each second-surface vertex.
  std::vector<double> level0_depth;
  std::vector<int> second_nearest;
  //! mesh::build_adjacency() of level 0 and of the second surface, computed beside the maps
  //! (empty otherwise: whoever needs one builds it).
  mesh::VertexAdjacency level0_adjacency, second_adjacency;
  std::vector<std::pair<std::string, double>> stage_seconds;
};

//! The transfer onto `patient` of one or several loaded atlases (same label table and levels;
//! InvalidInputError otherwise). Each atlas is aligned, matched and deformed on its own (one
//! atlas per job on the threads); with several, their votes are fused per vertex
//! (TransferOptions::fusion). The output does not depend on the thread count.
TransferResult run_transfer(const std::filesystem::path& patient, const std::vector<const Atlas*>& atlases,
                            const TransferOptions& o);
//! The same, the atlases loaded from `atlas_dirs` into *atlases (for write_transfer_outputs)
//! on a second thread while the patient is segmented when two or more threads are allowed.
//! The manifests are checked first, so an atlas of another format fails before any work.
//! With a non-empty `out_dir` (the folder write_transfer_outputs() will write) and two
//! threads or more, the patient's segment files are written into it while the atlases are
//! mapped (the same bytes).
TransferResult run_transfer(const std::filesystem::path& patient, const std::vector<std::filesystem::path>& atlas_dirs,
                            const TransferOptions& o, std::vector<Atlas>* atlases,
                            const std::filesystem::path& out_dir = {});

//! The atlas folders of `--atlas-list FILE`: one folder a line (blank lines and lines starting
//! with # skipped; relative paths are relative to the list's folder). InvalidInputError naming
//! the file when it is unreadable or empty.
std::vector<std::filesystem::path> read_atlas_list(const std::filesystem::path& file);

//! Writes everything write_segment_outputs() writes, plus labels/dseg.nii.gz, labels/dseg.tsv,
//! labels/confidence.nii.gz, label/level-0.atlas.label.gii, label/level-0.confidence.shape.gii,
//! match/level-K.tsv (several atlases: match/atlas-N/level-K.tsv), stats.tsv,
//! qc/level-0-atlas-labels.png and transfer.json.
void write_transfer_outputs(const std::filesystem::path& dir, const TransferResult& r,
                            const std::vector<Atlas>& atlases, const TransferOptions& o,
                            const std::string& command_line);

}  // namespace brainmatch::pipeline
