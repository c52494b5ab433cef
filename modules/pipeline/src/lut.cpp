// The look-up table format (TSV index/name/color or mricron's .nii.txt list) and the label
// files written with it.
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "atlas_files.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/input_file.h"
#include "brainmatch/core/version.h"
#include "brainmatch/render/render.h"
#include "gifti_arrays.h"

namespace brainmatch::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string hex_colour(const Rgb& c) {
  char s[8];
  std::snprintf(s, sizeof s, "#%02x%02x%02x", c.r, c.g, c.b);
  return s;
}

}  // namespace

std::string read_text(const fs::path& p, const std::string& what) {
  std::error_code ec;
  if (fs::exists(p, ec) || ec) require_regular_file(p, what);
  std::ifstream in(p, std::ios::binary);
  if (!in)
    throw InvalidInputError(p.string() + ": " + what +
                            " is missing; rebuild it with `brainmatch atlas build`");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

mesh::GiftiFile label_gifti(const std::vector<int>& labels, const std::vector<LutEntry>& lut,
                            const std::string& name, const mesh::GiftiStructure& structure) {
  mesh::GiftiFile f;
  f.metadata["generated_by"] = "brainmatch " + version();
  f.labels.push_back({0, "unknown", {0, 0, 0, 0}});
  for (const auto& e : lut) {
    if (e.index == 0) continue;
    f.labels.push_back({e.index, e.name, {e.rgb.r / 255.0f, e.rgb.g / 255.0f, e.rgb.b / 255.0f, 1.0f}});
  }
  f.arrays.push_back(int_array(labels, "NIFTI_INTENT_LABEL", name));
  mesh::set_structure(f, structure);
  return f;
}

volume::NiftiType label_type(const volume::Volume& v) {
  float hi = 0, lo = 0;
  for (float x : v.voxels) {
    hi = std::max(hi, x);
    lo = std::min(lo, x);
  }
  return hi <= 32767 && lo >= -32768 ? volume::NiftiType::kInt16 : volume::NiftiType::kInt32;
}

std::vector<LutEntry> read_lut(const fs::path& path) {
  std::istringstream in(without_bom(read_text(path, "the look-up table")));  // a BOM: spreadsheets write one
  std::vector<LutEntry> out;
  std::string line;
  bool tsv = false;
  int index_col = 0, name_col = 1, colour_col = -1, row = 0;
  std::set<int> seen;
  while (std::getline(in, line)) {
    ++row;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cols;
    if (line.find('\t') != std::string::npos) {
      std::stringstream s(line);
      for (std::string c; std::getline(s, c, '\t');) cols.push_back(c);
    } else {
      std::stringstream s(line);
      for (std::string c; s >> c;) cols.push_back(c);
    }
    if (row == 1 && !cols.empty() && cols[0] == "index") {
      tsv = true;
      for (std::size_t i = 0; i < cols.size(); ++i) {
        if (cols[i] == "index") index_col = static_cast<int>(i);
        if (cols[i] == "name") name_col = static_cast<int>(i);
        if (cols[i] == "color") colour_col = static_cast<int>(i);
      }
      continue;
    }
    if (static_cast<int>(cols.size()) <= std::max(index_col, name_col)) {
      throw InvalidInputError(path.string() + ": line " + std::to_string(row) +
                              " lacks an index or a name; expected `index<TAB>name[<TAB>color]`");
    }
    LutEntry e;
    try {
      std::size_t used = 0;
      e.index = std::stoi(cols[index_col], &used);
      if (used != cols[index_col].size()) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      throw InvalidInputError(path.string() + ": line " + std::to_string(row) + ": index '" +
                              cols[index_col] + "' is not an integer");
    }
    if (e.index < 0)
      throw InvalidInputError(path.string() + ": line " + std::to_string(row) + ": index " + std::to_string(e.index) +
                              " is negative; label indices are 0 (background) or more");
    e.name = cols[name_col];
    if (e.name.find_first_not_of(" \t") == std::string::npos)
      throw InvalidInputError(path.string() + ": line " + std::to_string(row) + ": index " + std::to_string(e.index) +
                              " has an empty name; give every label a name");
    e.rgb = label_colour(e.index);
    if (tsv && colour_col >= 0 && colour_col < static_cast<int>(cols.size()) &&
        cols[colour_col].size() == 7 && cols[colour_col][0] == '#') {
      const std::string hex = cols[colour_col].substr(1);
      if (hex.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos)
        throw InvalidInputError(path.string() + ": the color '" + cols[colour_col] + "' of index " +
                                std::to_string(e.index) + " is not #rrggbb hexadecimal");
      const unsigned long v = std::stoul(hex, nullptr, 16);
      e.rgb = {static_cast<std::uint8_t>(v >> 16), static_cast<std::uint8_t>(v >> 8),
               static_cast<std::uint8_t>(v)};
    }
    if (!seen.insert(e.index).second)
      throw InvalidInputError(path.string() + ": index " + std::to_string(e.index) + " appears twice");
    out.push_back(e);
  }
  if (out.empty()) throw InvalidInputError(path.string() + ": the look-up table has no entries");
  return out;
}

std::string lut_to_tsv(const std::vector<LutEntry>& lut) {
  std::ostringstream s;
  s << "index\tname\tcolor\n";
  for (const auto& e : lut) s << e.index << '\t' << e.name << '\t' << hex_colour(e.rgb) << '\n';
  return s.str();
}

}  // namespace brainmatch::pipeline
