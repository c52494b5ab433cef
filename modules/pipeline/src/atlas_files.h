#pragma once
// Internal to the pipeline module: what the atlas folder, the transfer run and the transfer
// outputs share (text files, label files, the atlas manifest).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "brainmatch/mesh/gifti.h"
#include "brainmatch/pipeline/transfer_pipeline.h"
#include "brainmatch/volume/io.h"

namespace brainmatch::pipeline {

//! The whole of a text file of the atlas; missing: an InvalidInputError naming `what` and
//! `brainmatch atlas build`.
std::string read_text(const std::filesystem::path& p, const std::string& what);

//! A per-vertex label GIFTI with the LUT as its label table (index 0 "unknown").
mesh::GiftiFile label_gifti(const std::vector<int>& labels, const std::vector<LutEntry>& lut,
                            const std::string& name, const mesh::GiftiStructure& structure);

//! int16 when every label fits, else int32.
volume::NiftiType label_type(const volume::Volume& v);

//! The manifest of an atlas folder, checked for the format and version.
nlohmann::json read_atlas_manifest(const std::filesystem::path& dir);

//! What load_atlas() takes from the manifest.
struct AtlasManifest {
  int levels = 0;
  double ribbon_coverage = 1.0;
  std::string label_kind = "surface";
  std::set<int> volume_labels;
  std::string label_set;
  std::optional<hemisphere::Plane> midsagittal;  //!< absent in atlases built before the split
  int vote_shortcut_neighbours = 0;              //!< 0: no kVoteShortcutFile (an atlas built before it)
  double vote_shortcut_voter_spacing_mm =
      0;                    //!< its voters' spacing; 0: all vertices (and before it was recorded)
  std::string brain_image;  //!< relative path of the brain T1; empty in an atlas built before it was stored
};

//! The atlas file of the vote's shortcut (transfer::VoteShortcut): two float arrays per
//! level-0 vertex, reach and gap (mm), for the manifest's `vote_shortcut_neighbours` and
//! `vote_shortcut_voter_spacing_mm`.
inline constexpr const char* kVoteShortcutFile = "vote-shortcut.shape.gii";

//! The manifest checked in full (format, version, every field load_atlas() reads) and every
//! atlas file it records checked for its size and CRC-32: the cheap part of load_atlas(), which
//! transfer runs before any work so that a damaged atlas is refused at once.
AtlasManifest check_atlas_manifest(const std::filesystem::path& dir);

}  // namespace brainmatch::pipeline
