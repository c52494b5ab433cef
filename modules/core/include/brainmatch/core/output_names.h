#pragma once
//! \file The BIDS-derivatives names of a subject's output files (README, "Output files").
//!
//! Every file a tool outside brainmatch opens lies in `DIR/anat/` and is named
//! `sub-<label>[_ses-<label>][_den-level<K>][_desc-<what>]_<suffix>.<extension>` (entities in
//! the BIDS order). Level 0 of the hierarchy is the native mesh and has no `den` entity; level
//! K > 0 is `den-levelK`, described by the sidecar P_den-levelK_dseg.json (`Density`). The
//! atlas labels carry the label set's name as `desc` (`desc-AAL`): BIDS 1.10, whose schema the
//! npm bids-validator checks, has no `atlas` entity for segmentations. Surfaces, surface data
//! and tables BIDS does not name yet, and brainmatch's own files (graphs, matches, pictures,
//! run.json, in `graph/`, `match/`, `qc/`), are listed in the cohort's `.bidsignore`.
#include <cstddef>
#include <filesystem>
#include <string>

namespace brainmatch {

//! A BIDS label from any text: its letters and digits, in order ("oasis-01" -> "oasis01").
std::string bids_label(const std::string& text);

//! The file-name prefix of a subject: "sub-X[_ses-Y]" when `subject` (or, empty, the image's
//! file name) holds BIDS entities, else "sub-" + bids_label(file name without extension).
std::string file_prefix(const std::string& subject, const std::filesystem::path& input);

//! The names of one subject's files in its output folder.
struct OutputNames {
  std::filesystem::path dir;  //!< the subject's folder (transfer -o DIR; OUT/sub-X in a cohort)
  std::string prefix;         //!< "sub-X[_ses-Y]"
  std::string surface = "white";  //!< the suffix of the surface that drives the matching
  //! The label set of the transferred labels (stored_names: from the one P_desc-A_dseg.tsv in
  //! anat/; empty: none).
  std::string atlas;

  std::filesystem::path anat(const std::string& entities_and_suffix) const;
  //! "" for level 0, "_den-levelK" for K > 0.
  static std::string den(std::size_t k);
  //! Level K of the driving surface: P[_den-levelK]_white.surf.gii.
  std::filesystem::path surface_level(std::size_t k) const;
  //! The other boundary at full resolution: P_pial.surf.gii (P_white.surf.gii with --surface pial).
  std::filesystem::path second_surface() const;
  //! For each level-0 vertex its representative at level K: P_desc-levelK_ancestor.func.gii.
  std::filesystem::path ancestor(std::size_t k) const;
  std::filesystem::path curvature(std::size_t k) const;  //!< P[_den-levelK]_curv.shape.gii
  std::filesystem::path thickness() const;               //!< P_thickness.shape.gii
  std::filesystem::path classes(std::size_t k) const;    //!< P[_den-levelK]_desc-curvclass_dseg.label.gii
  std::filesystem::path sulci(std::size_t k) const;      //!< P[_den-levelK]_desc-sulci_dseg.label.gii
  std::filesystem::path gyri(std::size_t k) const;       //!< P[_den-levelK]_desc-gyri_dseg.label.gii
  std::filesystem::path density_sidecar(std::size_t k) const;  //!< P_den-levelK_dseg.json (K > 0)
  std::filesystem::path brain_mask() const;              //!< P_desc-brain_mask.nii.gz
  std::filesystem::path brain_image() const;             //!< P_desc-brain_T1w.nii.gz (brainmask command)
  //! The transferred labels of the label set `set` (Atlas::label_set, e.g. AAL).
  std::filesystem::path surface_labels(const std::string& set) const;     //!< P_desc-AAL_dseg.label.gii
  std::filesystem::path surface_confidence(const std::string& set) const;  //!< P_desc-AALconfidence_probseg.shape.gii
  std::filesystem::path dseg(const std::string& set, const std::string& extension) const;  //!< P_desc-AAL_dseg.EXT
  std::filesystem::path confidence(const std::string& set) const;  //!< P_desc-AALconfidence_probseg.nii.gz
  std::filesystem::path stats(const std::string& set) const;       //!< P_desc-AAL_stats.tsv
  std::filesystem::path morph(const std::string& set) const;       //!< P_desc-AAL_morph.tsv
  std::filesystem::path sulcus_table() const;                        //!< P_desc-sulci_morph.tsv
  //! The names of one hemisphere's files ('L' or 'R'): the prefix gets `_hemi-L`, so that
  //! hemisphere('L').surface_level(0) is P_hemi-L_white.surf.gii.
  OutputNames hemisphere(char side) const;
  //! Per vertex of a hemisphere surface, its index in the whole-brain level-0 surface:
  //! P_hemi-L_desc-wholebrain_index.func.gii (on a hemisphere's names).
  std::filesystem::path whole_brain_index() const;
};

//! The names of the files in `dir`, as its run.json records them (`layout`), and `atlas` from
//! the one label table P_desc-A_dseg.tsv in anat/ (empty when there is none or several). Throws
//! InvalidInputError naming the file and `remedy` when run.json is missing or has no layout.
OutputNames stored_names(const std::filesystem::path& dir, const std::string& remedy);

//! The `.bidsignore` of a cohort output: the files BIDS does not name yet and brainmatch's own.
std::string bidsignore_text();

}  // namespace brainmatch
