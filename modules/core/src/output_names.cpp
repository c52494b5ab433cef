// The BIDS-derivatives names of a subject's files (output_names.h).
#include "brainmatch/core/output_names.h"

#include <cctype>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "brainmatch/core/error.h"

namespace brainmatch {

namespace fs = std::filesystem;

std::string bids_label(const std::string& text) {
  std::string out;
  for (const char c : text)
    if (std::isalnum(static_cast<unsigned char>(c)) != 0) out += c;
  return out;
}

namespace {

// "sub-X[_ses-Y]" found in `name` (at its start or after '_' or '/'), with labels cleaned;
// empty when there is none.
std::string bids_entities(const std::string& name) {
  std::size_t at = 0;
  while ((at = name.find("sub-", at)) != std::string::npos) {
    if (at == 0 || name[at - 1] == '_' || name[at - 1] == '/') break;
    ++at;
  }
  if (at == std::string::npos) return {};
  const auto label_at = [&](std::size_t from) {
    std::size_t end = from;
    while (end < name.size() && std::isalnum(static_cast<unsigned char>(name[end])) != 0) ++end;
    return name.substr(from, end - from);
  };
  const std::string sub = label_at(at + 4);
  if (sub.empty()) return {};
  std::string out = "sub-" + sub;
  const std::size_t after = at + 4 + sub.size();
  if (name.compare(after, 5, "_ses-") == 0) {
    const std::string ses = label_at(after + 5);
    if (!ses.empty()) out += "_ses-" + ses;
  }
  return out;
}

std::string without_extension(std::string name) {
  for (const char* ext : {".nii.gz", ".nii", ".mha", ".mhd", ".nrrd", ".mnc", ".dcm"}) {
    const std::string e = ext;
    if (name.size() > e.size() && name.compare(name.size() - e.size(), e.size(), e) == 0) {
      name.resize(name.size() - e.size());
      break;
    }
  }
  return name;
}

}  // namespace

std::string file_prefix(const std::string& subject, const fs::path& input) {
  if (std::string e = bids_entities(subject); !e.empty()) return e;
  const std::string name = without_extension(input.filename().string());
  if (std::string e = bids_entities(name); !e.empty()) return e;
  // A DICOM series is a folder: its name. Otherwise the file's name without extension.
  std::string label = bids_label(name.empty() ? input.parent_path().filename().string() : name);
  return "sub-" + (label.empty() ? std::string("unknown") : label);
}

fs::path OutputNames::anat(const std::string& rest) const { return dir / "anat" / (prefix + rest); }

std::string OutputNames::den(std::size_t k) { return k == 0 ? std::string() : "_den-level" + std::to_string(k); }

fs::path OutputNames::surface_level(std::size_t k) const { return anat(den(k) + "_" + surface + ".surf.gii"); }

fs::path OutputNames::second_surface() const {
  return anat(surface == "white" ? "_pial.surf.gii" : "_white.surf.gii");
}

fs::path OutputNames::ancestor(std::size_t k) const {
  return anat("_desc-level" + std::to_string(k) + "_ancestor.func.gii");
}

fs::path OutputNames::curvature(std::size_t k) const { return anat(den(k) + "_curv.shape.gii"); }
fs::path OutputNames::thickness() const { return anat("_thickness.shape.gii"); }
fs::path OutputNames::classes(std::size_t k) const { return anat(den(k) + "_desc-curvclass_dseg.label.gii"); }
fs::path OutputNames::sulci(std::size_t k) const { return anat(den(k) + "_desc-sulci_dseg.label.gii"); }
fs::path OutputNames::gyri(std::size_t k) const { return anat(den(k) + "_desc-gyri_dseg.label.gii"); }
fs::path OutputNames::brain_mask() const { return anat("_desc-brain_mask.nii.gz"); }
fs::path OutputNames::brain_image() const { return anat("_desc-brain_T1w.nii.gz"); }

fs::path OutputNames::density_sidecar(std::size_t k) const { return anat(den(k) + "_dseg.json"); }

fs::path OutputNames::surface_labels(const std::string& set) const { return anat("_desc-" + set + "_dseg.label.gii"); }
fs::path OutputNames::surface_confidence(const std::string& set) const {
  return anat("_desc-" + set + "confidence_probseg.shape.gii");
}
fs::path OutputNames::dseg(const std::string& set, const std::string& extension) const {
  return anat("_desc-" + set + "_dseg." + extension);
}
fs::path OutputNames::confidence(const std::string& set) const {
  return anat("_desc-" + set + "confidence_probseg.nii.gz");
}
fs::path OutputNames::stats(const std::string& set) const { return anat("_desc-" + set + "_stats.tsv"); }
fs::path OutputNames::morph(const std::string& set) const { return anat("_desc-" + set + "_morph.tsv"); }
fs::path OutputNames::sulcus_table() const { return anat("_desc-sulci_morph.tsv"); }
OutputNames OutputNames::hemisphere(char side) const {
  OutputNames h = *this;
  h.prefix += std::string("_hemi-") + side;
  return h;
}
fs::path OutputNames::whole_brain_index() const { return anat("_desc-wholebrain_index.func.gii"); }

OutputNames stored_names(const fs::path& dir, const std::string& remedy) {
  const fs::path run = dir / "run.json";
  std::ifstream in(run, std::ios::binary);
  if (!in) throw InvalidInputError(run.string() + ": missing, so the folder is not a brainmatch output; " + remedy);
  std::ostringstream text;
  text << in.rdbuf();
  const auto j = nlohmann::json::parse(text.str(), nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("layout") || !j["layout"].is_object() ||
      !j["layout"].contains("prefix") || !j["layout"]["prefix"].is_string() || !j["layout"].contains("surface") ||
      !j["layout"]["surface"].is_string())
    throw InvalidInputError(run.string() +
                            ": has no 'layout' (prefix and surface of the file names), so it was written by an "
                            "older brainmatch or is damaged; " + remedy);
  OutputNames names;
  names.dir = dir;
  names.prefix = j["layout"]["prefix"].get<std::string>();
  names.surface = j["layout"]["surface"].get<std::string>();
  if (names.prefix.rfind("sub-", 0) != 0 || (names.surface != "white" && names.surface != "pial"))
    throw InvalidInputError(run.string() + ": its 'layout' is not valid (prefix '" + names.prefix + "', surface '" +
                            names.surface + "'); " + remedy);
  const std::string head = names.prefix + "_desc-", tail = "_dseg.tsv";  // only label sets have a table
  std::error_code ec;
  int found = 0;
  for (fs::directory_iterator it(dir / "anat", ec), end; !ec && it != end; it.increment(ec)) {
    const std::string f = it->path().filename().string();
    if (f.size() > head.size() + tail.size() && f.compare(0, head.size(), head) == 0 &&
        f.compare(f.size() - tail.size(), tail.size(), tail) == 0) {
      const std::string a = f.substr(head.size(), f.size() - head.size() - tail.size());
      if (bids_label(a) == a) {
        names.atlas = a;
        ++found;
      }
    }
  }
  if (found != 1) names.atlas.clear();
  return names;
}

std::string bidsignore_text() {
  return "# brainmatch: the files BIDS (1.10) does not name yet (surfaces, surface data, morphometry\n"
         "# tables) and brainmatch's own (graphs, matches, QC pictures, logs, group tables).\n"
         "*.surf.gii\n*.shape.gii\n*.func.gii\n"
         "*_stats.tsv\n*_morph.tsv\n"
         "graph/\nmatch/\nqc/\nrun.json\ntransfer.json\nbrainmatch-status.json\n"
         "group/\nlogs/\n";
}

}  // namespace brainmatch
