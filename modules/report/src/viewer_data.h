#pragma once
// Internal to the report module: the viewer's data script from an output folder.
#include <filesystem>
#include <string>
#include <vector>

namespace brainmatch::report::detail {

// One row of labels/dseg.tsv.
struct LutRow {
  int index = 0;
  std::string name;
  std::string colour;  // #rrggbb
};

struct ViewerData {
  std::string script;  // window.BRAINMATCH_DATA = {...};
  bool has_labels = false;
  int surface_level = -1;  // -1: no surface
  long long surface_vertices = 0;
  std::string surface_colouring;  // "atlas labels", "sulci" or empty
};

// labels/dseg.nii.gz verbatim, the look-up table, and the coarsest surface level with a colour
// per vertex (the atlas label most of its level-0 descendants carry, or its sulcus).
ViewerData viewer_data(const std::filesystem::path& dir, const std::vector<LutRow>& lut,
                       std::vector<std::string>* notes);

}  // namespace brainmatch::report::detail
