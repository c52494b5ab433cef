#include "brainmatch/cohort/dataset.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "brainmatch/core/error.h"
#include "brainmatch/core/input_file.h"
#include "status_file.h"

namespace brainmatch::cohort {

namespace fs = std::filesystem;

namespace {

bool is_label(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
  });
}

std::string strip_prefix(const std::string& s, const std::string& prefix) {
  return s.rfind(prefix, 0) == 0 ? s.substr(prefix.size()) : s;
}

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

std::vector<fs::path> sorted_children(const fs::path& dir, const std::string& prefix, bool dirs) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    if (dirs ? e.is_directory() : !e.is_directory()) out.push_back(e.path());
  }
  if (ec) throw InvalidInputError(dir.string() + ": cannot list the folder (" + ec.message() + ")");
  std::sort(out.begin(), out.end());
  return out;
}

// The one *_T1w.nii[.gz] of an anat/ folder.
fs::path t1w_of(const fs::path& unit, const std::string& id) {
  const fs::path anat = unit / "anat";
  std::vector<fs::path> found;
  if (fs::is_directory(anat)) {
    for (const auto& f : sorted_children(anat, "", false)) {
      const std::string n = f.filename().string();
      if (ends_with(n, "_T1w.nii") || ends_with(n, "_T1w.nii.gz")) found.push_back(f);
    }
  }
  if (found.empty())
    throw InvalidInputError(anat.string() + ": no *_T1w.nii[.gz] for " + id +
                            "; add it, or leave the subject out with --participant-label");
  if (found.size() > 1)
    throw InvalidInputError(anat.string() + ": " + std::to_string(found.size()) + " T1w images for " + id +
                            " (" + found[0].filename().string() + ", " + found[1].filename().string() +
                            "); keep one, or list the images in a TSV (subject_id, path)");
  return fs::absolute(found[0]);
}

// Subjects outside `wanted` (when not empty) are not looked into.
std::vector<Subject> from_bids(const fs::path& root, const std::set<std::string>& wanted) {
  std::vector<Subject> out;
  for (const auto& sub : sorted_children(root, "sub-", true)) {
    const std::string sid = sub.filename().string();
    if (!wanted.empty() && !wanted.count(sid)) continue;
    if (!is_label(strip_prefix(sid, "sub-")))
      throw InvalidInputError(sub.string() + ": '" + sid +
                              "' is not a BIDS subject folder name (sub-<letters/digits>)");
    const auto sessions = sorted_children(sub, "ses-", true);
    if (sessions.empty()) {
      out.push_back({sid, t1w_of(sub, sid), fs::path(sid)});
      continue;
    }
    for (const auto& ses : sessions) {
      const std::string key = sid + "_" + ses.filename().string();
      out.push_back({key, t1w_of(ses, key), fs::path(sid) / ses.filename()});
    }
  }
  if (out.empty())
    throw InvalidInputError(
        root.string() +
        ": no sub-*/anat/*_T1w.nii[.gz] here; give a BIDS dataset or a TSV list (subject_id, path)");
  return out;
}

std::vector<Subject> from_tsv(const fs::path& tsv) {
  require_regular_file(tsv, "a subject list");
  std::ifstream in(tsv, std::ios::binary);
  if (!in) throw InvalidInputError(tsv.string() + ": cannot be read; check the path");
  std::string line;
  if (!std::getline(in, line))
    throw InvalidInputError(tsv.string() + ": empty; a TSV list needs a header with subject_id and path");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const auto header = split_tabs(without_bom(line));
  const auto col = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end())
      throw InvalidInputError(
          tsv.string() + ": no '" + name +
          "' column in the header; a subject list needs tab-separated columns subject_id and path");
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t id_col = col("subject_id"), path_col = col("path");
  std::vector<Subject> out;
  std::map<std::string, int> seen;  // id -> line
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto cells = split_tabs(line);
    const std::string where = tsv.string() + " line " + std::to_string(lineno);
    if (cells.size() <= std::max(id_col, path_col))
      throw InvalidInputError(where + ": fewer columns than the header; fill subject_id and path");
    const std::string label = strip_prefix(cells[id_col], "sub-");
    if (!is_label(label))
      throw InvalidInputError(where + ": subject_id '" + cells[id_col] +
                              "' is not a BIDS label (letters and digits only, optional sub- prefix)");
    const std::string id = "sub-" + label;
    if (seen.count(id))
      throw InvalidInputError(where + ": duplicate subject_id " + id + " (also on line " +
                              std::to_string(seen[id]) + "); give each subject one row");
    seen[id] = lineno;
    if (cells[path_col].empty()) throw InvalidInputError(where + ": empty path for " + id);
    fs::path p = cells[path_col];
    if (p.is_relative()) p = tsv.parent_path() / p;
    std::error_code ec;
    if (!fs::exists(p, ec))
      throw InvalidInputError(where + ": " + p.string() + " (" + id + ") does not exist; fix the path");
    out.push_back({id, fs::absolute(p).lexically_normal(), fs::path(id)});
  }
  if (out.empty()) throw InvalidInputError(tsv.string() + ": no subjects listed");
  std::sort(out.begin(), out.end(), [](const Subject& a, const Subject& b) { return a.id < b.id; });
  return out;
}

}  // namespace

std::vector<Subject> find_subjects(const fs::path& input,
                                   const std::vector<std::string>& participant_labels) {
  std::error_code ec;
  if (!fs::exists(input, ec))
    throw InvalidInputError(input.string() + ": does not exist; give a BIDS dataset folder or a TSV list");
  std::set<std::string> wanted;
  for (const auto& l : participant_labels) wanted.insert("sub-" + strip_prefix(l, "sub-"));
  const bool bids = fs::is_directory(input);
  if (bids) {
    // Unknown labels first: otherwise they would read as "no T1w in the dataset".
    for (const auto& w : wanted)
      if (!fs::is_directory(input / w))
        throw InvalidInputError(input.string() + ": --participant-label " + w.substr(4) +
                                ": no such subject folder (" + w + ") in the dataset");
  }
  std::vector<Subject> all = bids ? from_bids(input, wanted) : from_tsv(input);
  if (wanted.empty()) return all;
  std::vector<Subject> kept;
  std::set<std::string> found;
  for (auto& s : all) {
    const std::string sid = s.id.substr(0, s.id.find('_'));
    if (wanted.count(sid)) {
      found.insert(sid);
      kept.push_back(std::move(s));
    }
  }
  for (const auto& w : wanted)
    if (!found.count(w))
      throw InvalidInputError(input.string() + ": --participant-label " + w.substr(4) +
                              ": no such subject in the dataset");
  return kept;
}

}  // namespace brainmatch::cohort
