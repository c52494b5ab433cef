#pragma once
//! \file The `surface` job: volume -> smoothed volume -> isosurface -> largest component ->
//! multiresolution hierarchy, and its outputs.
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "brainmatch/brainmask/brainmask.h"
#include "brainmatch/core/output_names.h"
#include "brainmatch/hemisphere/hemisphere.h"
#include "brainmatch/hierarchy/hierarchy.h"
#include "brainmatch/matching/nearest.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/mesh/triangle_mesh.h"
#include "brainmatch/volume/io.h"
#include "brainmatch/volume/isovalue.h"
#include "brainmatch/volume/smooth.h"

namespace brainmatch::pipeline {

//! Below this share of the tissue above the isovalue inside the kept surface, an image is unfit
//! for labelling (SurfaceResult::enclosed_share).
inline constexpr double kMinEnclosedShare = 0.6;

//! Every option of the surface job.
struct SurfaceOptions {
  volume::ReadOptions read;
  brainmask::BrainMaskOptions brainmask;
  volume::SmoothOptions smooth;
  volume::IsovalueOptions isovalue;
  hierarchy::HierarchyOptions hierarchy;
  bool quiet = false;  //!< no progress on stderr
  //! Refuse (InvalidInputError) an image the front end finds unfit for labelling
  //! (brainmask::labelling_problem): set by the commands that label (transfer, atlas build,
  //! cohort). Otherwise, and with `force`, the problem is a warning in run.json and on stderr.
  bool refuse_unlabelable = false;
  bool force = false;
  int threads =
      0;  //!< worker threads (marching cubes, pictures); 0: one per core. Outputs never depend on it.
  //! The subject's name on the QC pictures, in run.json and in the report; empty:
  //! subject_label(input).
  std::string subject;
  //! Make the QC pictures of the front end (qc/brainmask.png, qc/isovalue.png) and the report
  //! viewer's copy of the T1 (qc/report-t1.js).
  bool pictures = true;
  void validate() const;
};

//! A subject's name from its image path: the BIDS entities sub-X[_ses-Y] when the file name
//! holds them, else "<folder>/<file name without .nii[.gz]>" (e.g. "oasis-02/t1").
std::string subject_label(const std::filesystem::path& input);

//! What the surface job computed, ready to be written or used by later stages.
struct SurfaceResult {
  std::filesystem::path input;
  volume::VolumeInfo info;
  volume::VolumeGeometry geometry;
  brainmask::BrainMask brain;         //!< the front end's mask, decision and evidence
  std::string brain_picture_png;      //!< qc/brainmask.png, encoded: the mask outline over the input
  std::string isovalue_picture_png;   //!< qc/isovalue.png, encoded: the Fig. 4 check at the isovalue
  std::string viewer_t1_js;           //!< qc/report-t1.js: the report viewer's copy of the input
  std::string subject;                //!< SurfaceOptions::subject or subject_label(input)
  std::string prefix;                 //!< the file names' "sub-X[_ses-Y]" (file_prefix(subject, input))
  volume::SurfaceKind surface = volume::SurfaceKind::kWhite;  //!< the boundary that drives the matching
  mesh::GiftiStructure structure;     //!< what every GIFTI of the subject records (gifti_structure)
  std::vector<std::string> warnings;  //!< for run.json (an unfit image let through by --force)
  volume::IsovalueChoice isovalue;
  //! The brain's plane of reflective symmetry (hemisphere::find_midsagittal_plane on the
  //! masked, corrected image): where the transfer splits the surface into its hemispheres.
  hemisphere::MidSagittalPlane midsagittal;
  int marching_cubes_vertices = 0;
  int marching_cubes_faces = 0;
  mesh::ComponentReport components;
  //! The kept surface's enclosed volume over the volume of the voxels above the isovalue; an
  //! image under kMinEnclosedShare is unfit for labelling (refused like the front end's).
  double enclosed_share = 0;
  hierarchy::SurfaceHierarchy hierarchy;
  //! The other tissue boundary at full resolution (the pial surface when the white one drives
  //! the matching, else the white one), its isovalue, and the cortical thickness (mm) at each
  //! vertex of level 0 between the two (morphometry::cortical_thickness).
  mesh::TriangleMesh second_surface;
  double second_isovalue = 0;
  std::vector<double> thickness;
  //! A k-d tree of level 0's vertices, built for the thickness and shared by the later
  //! searches on them (the hemispheres' split of the second surface, the ribbon painting;
  //! 0.06 s each on OASIS-02's 297 k vertices). Null when the thickness was not measured.
  std::shared_ptr<const matching::NearestPoints> level0_tree;
  std::vector<std::pair<std::string, double>> stage_seconds;
  long long peak_rss_bytes = 0;
};

//! The anatomy every GIFTI file of a run records: Cortex (one surface spans both hemispheres),
//! GrayWhite for the white surface, Pial for the pial one.
mesh::GiftiStructure gifti_structure(volume::SurfaceKind surface);

//! Reads and checks the image (InvalidInputError before anything else happens), then runs the
//! stages. The smoothed volume is returned through `smoothed` and the image as read through
//! `original` when not null (otherwise the image is released after the isovalue).
//! `on_level`, when set, is called with each hierarchy level as soon as it is built (see
//! hierarchy::build_hierarchy), for jobs that start work needing only that level.
SurfaceResult run_surface(
    const std::filesystem::path& image, const SurfaceOptions& options, volume::Volume* smoothed = nullptr,
    volume::Volume* original = nullptr,
    const std::function<void(std::size_t, const hierarchy::HierarchyLevel&)>& on_level = {});

//! The brain-mask job alone (the `brainmask` command, and `isovalue-check`).
struct BrainMaskJob {
  std::filesystem::path input;
  volume::VolumeInfo info;
  volume::Volume image;  //!< bias-corrected, zero outside the brain
  brainmask::BrainMask brain;
  std::string brain_picture_png;
};

//! Reads and checks the image, then finds the brain, corrects the bias field and masks it.
BrainMaskJob run_brain_mask(const std::filesystem::path& image, const SurfaceOptions& options);

//! The names of the subject's files in DIR (output_names.h).
OutputNames output_names(const std::filesystem::path& dir, const SurfaceResult& result);

//! Writes DIR/anat/P_desc-brain_mask.nii.gz, DIR/anat/P_desc-brain_T1w.nii.gz (the corrected,
//! masked image, float32), DIR/qc/brainmask.png and DIR/run.json.
void write_brain_mask_job(const std::filesystem::path& dir, const BrainMaskJob& job,
                          const SurfaceOptions& options, const std::string& command_line);

//! Writes DIR/anat/P_desc-brain_mask.nii.gz (uint8, the input's grid) and DIR/qc/brainmask.png.
void write_brain_mask_outputs(const std::filesystem::path& dir, const SurfaceResult& result);

//! Writes the levels DIR/anat/P[_den-levelK]_white.surf.gii with their ancestor maps, the other
//! surface and the thickness, the brain-mask outputs and DIR/run.json (each file atomically).
void write_surface_outputs(const std::filesystem::path& dir, const SurfaceResult& result,
                           const SurfaceOptions& options, const std::string& command_line);

//! Fails early, before any work, when `dir` cannot be an output folder.
void check_output_folder(const std::filesystem::path& dir);

}  // namespace brainmatch::pipeline
