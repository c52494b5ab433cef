// qc/report.html of one output folder: every section read from the files the run wrote.
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/version.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/report/report.h"
#include "brainmatch/volume/io.h"
#include "folder.h"
#include "viewer_data.h"

namespace brainmatch::report {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace detail;

namespace {

using Rows = std::vector<std::pair<std::string, std::string>>;  // key, HTML value

std::string kv_table(const Rows& rows) {
  std::string s = "<table class=\"kv\">\n";
  for (const auto& [k, v] : rows) s += "<tr><th>" + esc(k) + "</th><td>" + v + "</td></tr>\n";
  return s + "</table>\n";
}

// j[key] as T, or `def` when j is not an object, lacks the key or holds another type.
template <typename T>
T val(const json& j, const char* key, T def) {
  if (j.is_object() && j.contains(key)) {
    try {
      return j.at(key).get<T>();
    } catch (const json::exception&) {
    }
  }
  return def;
}
std::string val(const json& j, const char* key, const char* def) { return val<std::string>(j, key, def); }

const json& at(const json& j, const char* key) {
  static const json null = nullptr;
  return j.is_object() && j.contains(key) ? j.at(key) : null;
}

// The orientation code of a voxel-to-RAS matrix (nibabel's aff2axcodes: where each voxel axis
// points), e.g. "RAS", "ASL".
std::string orientation(const json& affine) {
  std::string code;
  for (int c = 0; c < 3; ++c) {
    int best = 0;
    double v = 0;
    for (int r = 0; r < 3; ++r) {
      const double x = affine.at(r).at(c).get<double>();
      if (std::abs(x) > std::abs(v)) {
        v = x;
        best = r;
      }
    }
    code += (v >= 0 ? "RAS" : "LPI")[best];
  }
  return code;
}

std::string spacing(const json& affine) {
  std::string s;
  for (int c = 0; c < 3; ++c) {
    double n = 0;
    for (int r = 0; r < 3; ++r) n += std::pow(affine.at(r).at(c).get<double>(), 2);
    s += (c ? " x " : "") + num(std::sqrt(n), 3);
  }
  return s + " mm";
}

// A qc/ picture with its caption, or a note that it is missing.
struct Page {
  fs::path dir;
  OutputNames names;  // the folder's file names (folder_names)
  // A file of `names` relative to the folder, for link().
  std::string rel(const fs::path& path) const { return path.lexically_relative(dir).generic_string(); }
  std::vector<std::string> notes;
  std::string figure(const std::string& file, const std::string& caption) {
    if (!fs::exists(dir / "qc" / file)) {
      notes.push_back("qc/" + file + " is missing (run with pictures)");
      return "<p class=\"missing\">qc/" + esc(file) + " is missing.</p>\n";
    }
    return "<figure><a href=\"" + esc(file) + "\"><img src=\"" + esc(file) + "\" alt=\"" + esc(caption) +
           "\"></a><figcaption>" + esc(caption) + "</figcaption></figure>\n";
  }
  // A link to DIR/rel when it exists (relative to qc/), else the bare name.
  std::string link(const std::string& rel) const {
    if (!fs::exists(dir / rel)) return "<code>" + esc(rel) + "</code>";
    return "<a href=\"../" + esc(rel) + "\"><code>" + esc(rel) + "</code></a>";
  }
};

std::vector<LutRow> read_lut_rows(const fs::path& path) {
  std::vector<LutRow> out;
  const auto rows = read_tsv(path);
  for (std::size_t i = 1; i < rows.size(); ++i) {
    if (rows[i].size() < 2) continue;
    try {
      LutRow r;
      r.index = std::stoi(rows[i][0]);
      r.name = rows[i][1];
      r.colour = rows[i].size() > 2 ? rows[i][2] : "#c8c8c8";
      if (r.index != 0) out.push_back(r);
    } catch (const std::exception&) {
    }
  }
  return out;
}

// The Table 1 classes with their names and colours, from a classes label file.
std::string classes_legend(const OutputNames& names, int levels) {
  for (int k = levels - 1; k >= 0; --k) {
    const fs::path p = names.classes(static_cast<std::size_t>(k));
    if (!fs::exists(p)) continue;
    try {
      const auto f = mesh::read_gifti(p);
      std::string s = "<ul class=\"legend\">";
      for (const auto& l : f.labels) {
        if (l.key == 0) continue;
        s += "<li><span class=\"swatch\" style=\"background:" +
             hex_colour(static_cast<int>(std::lround(255 * l.rgba[0])),
                        static_cast<int>(std::lround(255 * l.rgba[1])),
                        static_cast<int>(std::lround(255 * l.rgba[2]))) +
             "\"></span>" + esc(l.name) + "</li>";
      }
      return s + "</ul>\n";
    } catch (const std::exception&) {
    }
  }
  return "";
}

std::string warnings_section(const json& run, const json& status, const std::vector<std::string>& notes) {
  std::vector<std::string> items;
  if (status.is_object() && val(status, "status", "") == "failed")
    items.push_back("<strong>This subject failed:</strong> " +
                    esc(val(status, "error", "no error recorded")));
  for (const auto& w : at(run, "warnings"))
    if (w.is_string()) items.push_back(esc(w.get<std::string>()));
  if (val(at(run, "options"), "force", false))
    items.push_back("Run with <code>--force</code>: an image the front end finds unfit is labelled anyway.");
  std::string s = "<section id=\"warnings\" class=\"" + std::string(items.empty() ? "ok" : "warn") + "\">\n";
  if (items.empty()) {
    s += "<p>No warnings.</p>\n";
  } else {
    s += "<h2>Warnings (" + std::to_string(items.size()) + ")</h2>\n<ul>\n";
    for (const auto& i : items) s += "<li>" + i + "</li>\n";
    s += "</ul>\n";
  }
  if (!notes.empty()) {
    s += "<p class=\"notes\">This page lacks:</p>\n<ul class=\"notes\">\n";
    for (const auto& n : notes) s += "<li>" + esc(n) + "</li>\n";
    s += "</ul>\n";
  }
  return s + "</section>\n";
}

std::string input_section(Page& p, const json& run) {
  const json& in = at(run, "input");
  Rows rows;
  rows.emplace_back("file", "<code>" + esc(val(in, "path", "n/a")) + "</code>");
  rows.emplace_back("format", esc(val(in, "format", "n/a")));
  if (in.contains("size")) rows.emplace_back("grid", esc(text(in["size"])) + " voxels");
  if (in.contains("voxel_to_ras")) {
    rows.emplace_back("spacing", spacing(in["voxel_to_ras"]));
    rows.emplace_back("orientation", esc(orientation(in["voxel_to_ras"])) + " (where the voxel axes point)");
  }
  rows.emplace_back("header form used", esc(val(in, "world_transform", "n/a")) +
                                            " (NIfTI: sform if its code &gt; 0, else qform, else pixdim)");
  rows.emplace_back("volumes in the file", esc(text(at(in, "volumes_in_file"))));
  if (in.contains("dicom_series_uid")) rows.emplace_back("DICOM series", esc(text(in["dicom_series_uid"])));
  (void)p;
  return "<section id=\"input\"><h2>1. Input</h2>\n" + kv_table(rows) + "</section>\n";
}

std::string brain_section(Page& p, const json& run) {
  const json& b = at(run, "brain_mask");
  const json& e = at(b, "evidence");
  Rows rows;
  rows.emplace_back("decision", "<strong>" + esc(val(b, "decision", "n/a")) + "</strong> (--skull-strip " +
                                    esc(val(b, "skull_strip", "auto")) + ")");
  if (!at(b, "mask_file").is_null())
    rows.emplace_back("mask from", "<code>" + esc(text(b["mask_file"])) + "</code>");
  rows.emplace_back("evidence", esc(val(e, "reason", "n/a")));
  rows.emplace_back("shell dip, deep recovery",
                    num(at(e, "shell_dip"), 2) + ", " + num(at(e, "deep_recovery"), 2));
  rows.emplace_back(
      "foreground",
      num(at(e, "foreground_ml"), 0) + " ml (" +
          num(at(e, "foreground_share").is_number() ? 100 * e["foreground_share"].get<double>() : NAN, 0) +
          " % of the field of view)");
  rows.emplace_back("brain volume", num(at(b, "brain_ml"), 0) + " ml");
  if (const json& r = at(b, "registration"); r.is_object())
    rows.emplace_back("Colin27 registration", "Mattes MI " + num(at(r, "mattes_mi"), 3) + ", " +
                                                  esc(text(at(r, "iterations"))) + " iterations, scale " +
                                                  num(at(r, "scale"), 3) + ", Dice refined vs prior " +
                                                  num(at(r, "dice_refined_vs_prior"), 3));
  if (const json& c = at(b, "contrast"); c.is_object())
    rows.emplace_back("contrast check", "neighbour correlation " + num(at(c, "neighbour_correlation"), 3) +
                                            ", edge/core " + num(at(c, "edge_to_core"), 2) +
                                            (val(c, "problem", "").empty()
                                                 ? ", no problem found"
                                                 : ", problem: " + esc(c["problem"].get<std::string>())));
  rows.emplace_back("mask file", p.link("mask/brainmask.nii.gz"));
  std::string s = "<section id=\"brain-mask\"><h2>2. Brain mask</h2>\n" + kv_table(rows);
  s += p.figure("brainmask.png", "The brain mask's outline (red) over the image as read");
  return s + "</section>\n";
}

std::string bias_section(const json& run) {
  const json& bc = at(at(run, "brain_mask"), "bias_correction");
  Rows rows;
  const bool applied = val(bc, "applied", false);
  rows.emplace_back("N4 bias field", applied ? "<strong>applied</strong>"
                                             : "not applied: " + esc(val(bc, "skipped_because", "n/a")));
  rows.emplace_back("field spread (2nd-98th percentile)",
                    num(at(bc, "field_p2"), 3) + " – " + num(at(bc, "field_p98"), 3));
  rows.emplace_back("rule", "applied when the field varies by 10 % or more inside the brain");
  return "<section id=\"bias\"><h2>3. Bias correction</h2>\n" + kv_table(rows) + "</section>\n";
}

std::string isovalue_section(Page& p, const json& run) {
  const json& iv = at(run, "isovalue");
  if (!iv.is_object()) return "";
  Rows rows;
  rows.emplace_back("isovalue",
                    "<strong>" + num(at(iv, "value"), 2) + "</strong> (" + esc(val(iv, "method", "")) + ")");
  rows.emplace_back("white / pial", num(at(iv, "white"), 2) + " / " + num(at(iv, "pial"), 2));
  rows.emplace_back("Otsu (2 classes; 3 classes)",
                    num(at(iv, "otsu2"), 2) + "; " + esc(text(at(iv, "otsu3"))));
  rows.emplace_back("3-class fractions", esc(text(at(iv, "otsu3_fractions"))));
  rows.emplace_back("CSF class found", esc(text(at(iv, "csf_class"))));
  const json& c = at(run, "counts");
  rows.emplace_back("kept surface", "largest of " + esc(text(at(c, "components"))) +
                                        " components, encloses " +
                                        num(at(c, "enclosed_share_above_isovalue").is_number()
                                                ? 100 * c["enclosed_share_above_isovalue"].get<double>()
                                                : NAN,
                                            1) +
                                        " % of the voxels above the isovalue");
  std::string s = "<section id=\"isovalue\"><h2>4. Isovalue</h2>\n" + kv_table(rows);
  s += p.figure(
      "isovalue.png",
      "Fig. 4 check: the cross-section of the isosurface of the smoothed image (red) over the image");
  return s + "</section>\n";
}

std::string hierarchy_section(Page& p, const json& run) {
  const json& levels = at(run, "levels");
  if (!levels.is_array() || levels.empty()) return "";
  std::string s = "<section id=\"hierarchy\"><h2>5. Surface hierarchy and segmentation</h2>\n";
  s += "<table class=\"data\"><thead><tr><th>level</th><th>vertices (% requested)</th><th>faces</th>"
       "<th>sulci</th><th>graph edges</th><th>gyri</th></tr></thead><tbody>\n";
  for (const auto& l : levels)
    s += "<tr><td>" + esc(text(at(l, "level"))) + "</td><td>" + esc(text(at(l, "vertices"))) + " (" +
         num(at(l, "vertex_fraction_requested").is_number()
                 ? 100 * l["vertex_fraction_requested"].get<double>()
                 : NAN,
             0) +
         " %)</td><td>" + esc(text(at(l, "faces"))) + "</td><td>" + esc(text(at(l, "sulci"))) + "</td><td>" +
         esc(text(at(l, "graph_edges"))) + "</td><td>" + esc(text(at(l, "gyri"))) + "</td></tr>\n";
  s += "</tbody></table>\n";
  if (!levels[0].contains("sulci")) return s + "</section>\n";  // the surface job alone
  s += "<p>Curvature classes (Table 1 of Vivodtzev et al. 2003):</p>\n" +
       classes_legend(p.names, static_cast<int>(levels.size()));
  for (const auto& l : levels) {
    const std::string k = text(at(l, "level"));
    s += "<h3>Level " + esc(k) + ": " + esc(text(at(l, "vertices"))) +
         " vertices</h3>\n<div class=\"pair\">\n";
    s += p.figure("level-" + k + "-classes.png", "Level " + k + ": curvature classes");
    s += p.figure("level-" + k + "-sulci.png",
                  "Level " + k + ": sulci (colour per sulcus) and the sulcus graph");
    s += "</div>\n";
  }
  return s + "</section>\n";
}

// One atlas's matching figures (transfer.json's top level with one atlas, atlases[i] with several).
std::string matching_table(const json& a, const json& run) {
  const json& levels = at(run, "levels");
  std::string s =
      "<table class=\"data\"><thead><tr><th>level</th><th>patient sulci</th><th>matched</th>"
      "<th>share matched</th><th>mean residual (mm)</th><th>unmatched patient / "
      "atlas</th></tr></thead><tbody>\n";
  for (const auto& l : at(a, "levels")) {
    const int k = val(l, "level", 0);
    double sulci = NAN;
    if (levels.is_array() && k < static_cast<int>(levels.size()) && at(levels[k], "sulci").is_number())
      sulci = levels[k]["sulci"].get<double>();
    const double matched = val(l, "matched", 0.0);
    s += "<tr><td>" + std::to_string(k) + "</td><td>" + num(sulci, 0) + "</td><td>" + num(matched, 0) +
         "</td><td>" + num(sulci > 0 ? 100 * matched / sulci : NAN, 1) + " %</td><td>" +
         num(at(l, "mean_residual_mm"), 2) + "</td><td>" + esc(text(at(l, "unmatched_patient"))) + " / " +
         esc(text(at(l, "unmatched_atlas"))) + "</td></tr>\n";
  }
  s += "</tbody></table>\n";
  const json& al = at(a, "alignment");
  const double score = at(al, "score").is_number() ? al["score"].get<double>() : NAN;
  const double runner = at(al, "runner_up_score").is_number() ? al["runner_up_score"].get<double>() : NAN;
  Rows rows;
  rows.emplace_back("global alignment score", "<strong>" + num(score, 3) + "</strong> against " +
                                                  num(runner, 3) + " for the runner-up start (margin " +
                                                  num(score - runner, 3) + "; start " +
                                                  esc(text(at(al, "chosen_start"))) + " chosen)");
  rows.emplace_back("dense-level agreement",
                    num(at(al, "dense_level_agreement"), 3) + " (refused below 0.12: the alignment failed)");
  rows.emplace_back("trimmed RMS, scale",
                    num(at(al, "trimmed_rms_mm"), 2) + " mm, " + num(at(al, "scale"), 3));
  const json& d = at(a, "deformation");
  rows.emplace_back("deformation graph", esc(text(at(d, "nodes"))) + " nodes, largest node translation " +
                                             num(at(d, "largest_node_translation_mm"), 1) + " mm");
  if (a.contains("mean_local_fit_weight"))
    rows.emplace_back("mean local fit weight", num(at(a, "mean_local_fit_weight"), 3));
  return s + kv_table(rows);
}

std::string matching_section(Page& p, const json& run, const json& tr) {
  if (!tr.is_object()) return "";
  std::string s = "<section id=\"matching\"><h2>6. Matching</h2>\n";
  if (tr.contains("atlases")) {
    int i = 1;
    for (const auto& a : tr["atlases"]) {
      s += "<h3>Atlas " + std::to_string(i++) + ": <code>" + esc(val(a, "atlas", "")) + "</code></h3>\n";
      s += matching_table(a, run);
    }
  } else {
    s += "<p>Atlas <code>" + esc(val(tr, "atlas", "n/a")) + "</code></p>\n" + matching_table(tr, run);
  }
  s += p.figure("matched-sulci.png",
                "Coarsest level: each matched pair of sulci in one colour on the patient (top) and the atlas "
                "(bottom); unmatched sulci dark grey");
  return s + "</section>\n";
}

std::string labels_section(Page& p, const json& tr, const std::vector<LutRow>& lut) {
  if (!tr.is_object()) return "";
  std::string s = "<section id=\"labels\"><h2>7. Labels</h2>\n";
  Rows rows;
  rows.emplace_back(
      "painting", esc(val(tr, "ribbon_painting", "n/a")) + ", ribbon " + num(at(tr, "ribbon_mm"), 1) + " mm");
  rows.emplace_back("mean vertex confidence", num(at(tr, "mean_vertex_confidence"), 3));
  const std::string& a = p.names.atlas;
  rows.emplace_back("label map", p.link(p.rel(p.names.dseg(a, "nii.gz"))) + " (+ " +
                                     p.link(p.rel(p.names.dseg(a, "tsv"))) + ", " +
                                     p.link(p.rel(p.names.dseg(a, "json"))) + ")");
  s += kv_table(rows);
  s += p.figure("labels-slices.png",
                "The labels over five slices per axis of the T1 (neurological: patient right on the right)");
  s += p.figure("level-0-atlas-labels.png", "The transferred labels on the patient's surface");
  if (tr.contains("atlases"))
    s += p.figure("confidence-slices.png",
                  "Label confidence of the fused vote over the same slices (dark red 0 to yellow 1)");
  s += "<details><summary>Label legend (" + std::to_string(lut.size()) +
       " labels)</summary><ul class=\"legend\">";
  for (const auto& e : lut)
    s += "<li><span class=\"swatch\" style=\"background:" + esc(e.colour) + "\"></span>" +
         std::to_string(e.index) + " " + esc(e.name) + "</li>";
  return s + "</ul></details>\n</section>\n";
}

// The hemisphere split of a transfer (transfer.json "hemispheres", run.json "midsagittal_plane").
std::string hemispheres_section(Page& p, const json& run, const json& tr) {
  const json& h = at(tr, "hemispheres");
  if (!h.is_object()) return "";
  const json& plane = at(run, "midsagittal_plane");
  std::string s = "<section id=\"hemispheres\"><h2>8. Hemispheres</h2>\n";
  s += "<p>The level-0 surface cut into its two hemispheres at the brain's plane of reflective symmetry "
       "(tilt " + num(val(plane, "tilt_deg", NAN), 1) + " degrees, symmetry correlation " +
       num(val(plane, "symmetry_correlation", NAN), 3) + "), without the cerebellum, the brainstem and, "
       "for a parcellation, the unlabelled medial wall (" + num(val(at(h, "cortex"), "dropped_area_mm2", NAN), 0) +
       " mm&sup2; dropped).</p>\n";
  s += "<table class=\"data\"><thead><tr><th>hemisphere</th><th>vertices</th><th>area (mm&sup2;)</th>"
       "<th>boundary edges</th><th>Euler characteristic</th></tr></thead><tbody>\n";
  for (const char* side : {"left", "right"}) {
    const json& x = at(h, side);
    s += std::string("<tr><td>") + side + "</td><td>" + esc(text(at(x, "vertices"))) + "</td><td>" +
         num(val(x, "area_mm2", NAN), 0) + "</td><td>" + esc(text(at(x, "boundary_edges"))) + "</td><td>" +
         esc(text(at(x, "euler_characteristic"))) + "</td></tr>\n";
  }
  s += "</tbody></table>\n";
  s += p.figure("hemispheres.png", "Each hemisphere's lateral and medial side, coloured by the transferred labels");
  return s + "</section>\n";
}

std::string viewer_section(const ViewerData& v, bool has_t1, bool has_viewer) {
  if (!has_t1 && !v.has_labels && v.surface_level < 0) return "";  // nothing to show (a failed subject)
  std::string s = "<section id=\"viewer\"><h2>9. Viewer</h2>\n";
  if (!has_viewer) {
    return s +
           "<p class=\"missing\">The 3-D viewer (niivue) was not installed when this report was written; run "
           "<code>scripts/setup</code>, then <code>brainmatch report DIR</code>.</p>\n</section>\n";
  }
  s += "<p>" + std::string(has_t1 ? "The T1" : "No T1 copy") +
       (v.has_labels ? " with the label map over it" : "") +
       " (drag to move the crosshair, scroll to change slices), and the ";
  s += v.surface_level >= 0
           ? "level-" + std::to_string(v.surface_level) + " surface (" + std::to_string(v.surface_vertices) +
                 " vertices, coloured by " + (v.surface_colouring.empty() ? "nothing" : v.surface_colouring) +
                 ") in 3-D (drag to turn)."
           : "no surface (none was written).";
  s += "</p>\n<div class=\"controls\"><label>label opacity <input type=\"range\" id=\"label-opacity\" "
       "min=\"0\" "
       "max=\"100\" value=\"50\"></label></div>\n";
  s += "<div class=\"viewer\"><canvas id=\"viewer-slices\" width=\"900\" height=\"320\"></canvas>"
       "<canvas id=\"viewer-surface\" width=\"440\" height=\"320\"></canvas></div>\n";
  s += "<p id=\"viewer-status\" class=\"notes\">loading the viewer…</p>\n";
  return s + "</section>\n";
}

std::string label_table_section(const Page& p, const std::vector<LutRow>& lut) {
  if (lut.empty()) return "";
  std::map<int, std::vector<std::string>> stats;  // index -> cells after the name
  std::vector<std::string> header;
  const auto rows = read_tsv(p.names.stats(p.names.atlas));
  if (!rows.empty()) header.assign(rows[0].begin() + std::min<std::size_t>(2, rows[0].size()), rows[0].end());
  for (std::size_t i = 1; i < rows.size(); ++i) {
    if (rows[i].size() < 2) continue;
    try {
      stats[std::stoi(rows[i][0])] = std::vector<std::string>(rows[i].begin() + 2, rows[i].end());
    } catch (const std::exception&) {
    }
  }
  std::string s =
      "<section id=\"label-table\"><h2>10. Per-label table</h2>\n<p>One row per label of the look-up "
      "table (<code>" + esc(p.rel(p.names.dseg(p.names.atlas, "tsv"))) + "</code>), figures from <code>" +
      esc(p.rel(p.names.stats(p.names.atlas))) + "</code>; click a column "
      "to sort.</p>\n<table class=\"data sortable\" id=\"labels-table\"><thead><tr>"
      "<th data-type=\"num\">index</th><th>colour</th><th>name</th>";
  for (const auto& h : header) s += "<th data-type=\"num\">" + esc(h) + "</th>";
  s += "</tr></thead><tbody>\n";
  for (const auto& e : lut) {
    s += "<tr><td>" + std::to_string(e.index) +
         "</td><td><span class=\"swatch\" style=\"background:" + esc(e.colour) + "\"></span></td><td>" +
         esc(e.name) + "</td>";
    const auto it = stats.find(e.index);
    for (std::size_t c = 0; c < header.size(); ++c)
      s += "<td>" + (it != stats.end() && c < it->second.size() ? esc(it->second[c]) : std::string("n/a")) +
           "</td>";
    s += "</tr>\n";
  }
  return s + "</tbody></table>\n</section>\n";
}

std::string timings_table(const json& t) {
  std::string s = "<table class=\"data\"><tbody>\n";
  for (auto it = t.begin(); it != t.end(); ++it)
    s += "<tr><th>" + esc(it.key()) + "</th><td>" + num(it.value(), 2) + " s</td></tr>\n";
  return s + "</tbody></table>\n";
}

std::string citation(const json& run, const json& tr) {
  const json& b = at(run, "brain_mask");
  const json& iv = at(run, "isovalue");
  std::string levels;
  for (const auto& l : at(run, "levels"))
    levels += (levels.empty() ? "" : ", ") +
              num(at(l, "vertex_fraction_requested").is_number()
                      ? 100 * l["vertex_fraction_requested"].get<double>()
                      : NAN,
                  0) +
              " %";
  std::string s =
      "Brain images were processed with brainmatch " + esc(val(run, "brainmatch_version", version())) +
      ". The image was " +
      (val(b, "decision", "") == "head"
           ? std::string("found to be a head; its brain was extracted by "
                         "registering the Colin27 head template and refining "
                         "the carried brain with the image's tissues")
           : "taken as a skull-stripped brain (" + esc(val(b, "decision", "n/a")) + ")") +
      (val(at(b, "bias_correction"), "applied", false) ? ", and its bias field was corrected with N4 "
                                                         "(Tustison et al., 2010)"
                                                       : "; no bias correction was needed") +
      ". The " + esc(val(at(run, "options"), "surface", "white")) +
      " surface was extracted with marching cubes at an isovalue chosen from the tissue intensities (" +
      num(at(iv, "value"), 1) + ", " + esc(val(iv, "method", "")) +
      "), simplified into a multiresolution hierarchy (" + levels +
      " of the vertices) and segmented into sulci and gyri by discrete curvature, with a sulcus graph "
      "per level, following Vivodtzev et al. (2003).";
  if (tr.is_object()) {
    const std::size_t atlases = tr.contains("atlases") ? tr["atlases"].size() : 1;
    s += " The sulcus graphs of " +
         (atlases == 1 ? "the atlas (" + esc(val(tr, "atlas", "")) + ")"
                       : std::to_string(atlases) + " atlases") +
         " and the patient were matched coarse to fine after a global similarity alignment, a smooth "
         "deformation graph was fitted to the matched sulci, and the atlas labels were carried onto the "
         "patient's surface and painted into its cortical ribbon (" +
         num(at(tr, "ribbon_mm"), 0) + " mm)" +
         (atlases > 1 ? ", the atlases' votes fused per vertex weighted by their local fit" : std::string()) +
         ".";
  }
  s += " Processing used ITK, OpenMesh, Eigen, Ceres Solver and the Boost Graph Library.";
  return s;
}

std::string provenance_section(Page& p, const json& run, const json& tr, const json& status) {
  std::string s = "<section id=\"provenance\"><h2>11. Provenance</h2>\n";
  Rows rows;
  rows.emplace_back("brainmatch version",
                    esc(val(run, "brainmatch_version",
                            status.is_object() ? val(status, "brainmatch_version", "n/a") : "n/a")));
  rows.emplace_back("command line", "<code>" + esc(val(run, "command", "n/a")) + "</code>");
  if (tr.is_object()) {
    std::string atlases;
    if (tr.contains("atlases")) {
      for (const auto& a : tr["atlases"]) atlases += "<code>" + esc(val(a, "atlas", "")) + "</code><br>";
      atlases += "fusion: " + esc(val(at(tr, "fusion"), "method", "n/a"));
    } else {
      atlases = "<code>" + esc(val(tr, "atlas", "n/a")) + "</code>";
    }
    rows.emplace_back("atlas", atlases);
  }
  double peak = at(run, "peak_rss_bytes").is_number() ? run["peak_rss_bytes"].get<double>() : NAN;
  if (at(tr, "peak_rss_bytes").is_number())
    peak = std::max(std::isnan(peak) ? 0.0 : peak, tr["peak_rss_bytes"].get<double>());
  if (status.is_object() && at(status, "peak_rss_bytes").is_number())
    peak = std::max(std::isnan(peak) ? 0.0 : peak, status["peak_rss_bytes"].get<double>());
  rows.emplace_back("peak memory", num(peak / 1e6, 0) + " MB");
  if (status.is_object()) {
    rows.emplace_back("cohort status", esc(val(status, "status", "n/a")) + " in " +
                                           num(at(status, "seconds"), 1) + " s on " +
                                           esc(val(status, "host", "n/a")));
  }
  rows.emplace_back("files", p.link("run.json") + " " + p.link("transfer.json") + " " + p.link(p.rel(p.names.stats(p.names.atlas))) +
                                 " " + p.link("brainmatch-status.json"));
  s += kv_table(rows);
  s += "<div class=\"pair\"><div><h3>Options</h3>";
  Rows options;
  for (auto it = at(run, "options").begin(); it != at(run, "options").end(); ++it)
    options.emplace_back(it.key(), esc(text(it.value())));
  s += kv_table(options) + "</div><div><h3>Timings</h3>";
  if (at(run, "timings_seconds").is_object())
    s += "<p>surface and segmentation</p>" + timings_table(run["timings_seconds"]);
  if (at(at(run, "brain_mask"), "timings_seconds").is_object())
    s += "<p>brain mask</p>" + timings_table(run["brain_mask"]["timings_seconds"]);
  if (at(tr, "timings_seconds").is_object()) s += "<p>transfer</p>" + timings_table(tr["timings_seconds"]);
  s += "</div></div>\n";
  if (run.is_object()) {
    s += "<h3>Methods paragraph</h3>\n<p class=\"citation\">" + citation(run, tr) + "</p>\n";
    s +=
        "<p class=\"notes\">References: F. Vivodtzev, L. Linsen, G.-P. Bonneau, B. Hamann, K. I. Joy, B. A. "
        "Olshausen, Hierarchical isosurface segmentation based on discrete curvature, Proc. VisSym 2003. N. "
        "J. "
        "Tustison et al., N4ITK: improved N3 bias correction, IEEE Trans. Med. Imaging 29(6):1310-1320, "
        "2010. "
        "Cite the atlas you used as well (for the default Colin27/AAL atlas: C. J. Holmes et al., J. Comput. "
        "Assist. Tomogr. 22(2):324-333, 1998; N. Tzourio-Mazoyer et al., NeuroImage 15(1):273-289, "
        "2002).</p>\n";
  }
  return s + "</section>\n";
}

std::string subject_name(const json& run, const json& status, const fs::path& dir) {
  if (status.is_object() && status.contains("subject")) return status["subject"].get<std::string>();
  if (run.is_object() && run.contains("subject")) return run["subject"].get<std::string>();
  return fs::absolute(dir).lexically_normal().filename().string();
}

}  // namespace

ReportSummary write_subject_report(const fs::path& dir, const ReportOptions& options) {
  Page p;
  p.dir = dir;
  const json run = read_json(dir / "run.json", &p.notes);
  const json tr = read_json(dir / "transfer.json", &p.notes);
  const json status = read_json(dir / "brainmatch-status.json", &p.notes);
  if (!run.is_object() && !status.is_object())
    throw InvalidInputError(dir.string() +
                            ": neither run.json nor brainmatch-status.json; give a folder written by "
                            "brainmatch (transfer, segment, surface or a cohort subject)");
  fs::create_directories(dir / "qc");
  p.names = folder_names(dir);
  const std::vector<LutRow> lut =
      p.names.atlas.empty() ? std::vector<LutRow>{} : read_lut_rows(p.names.dseg(p.names.atlas, "tsv"));

  // The T1 copy: written by the run; else made from run.json's input if it can still be read.
  bool has_t1 = fs::exists(dir / "qc" / "report-t1.js");
  if (!has_t1 && run.is_object() && at(at(run, "input"), "path").is_string()) {
    try {
      write_viewer_t1(dir, volume::read_volume(run["input"]["path"].get<std::string>()));
      has_t1 = true;
    } catch (const std::exception& e) {
      p.notes.push_back(std::string("the viewer's T1 (the input could not be read: ") + e.what() + ")");
    }
  }
  const ViewerData viewer = viewer_data(dir, lut, &p.notes);
  write_file_atomically(dir / "qc" / "report-data.js", viewer.script);
  bool has_viewer = false;
  if (!options.viewer_script.empty() && fs::exists(options.viewer_script)) {
    if (const auto js = read_file(options.viewer_script)) {
      const auto old = read_file(dir / "qc" / "niivue.umd.js");
      if (!old || *old != *js) write_file_atomically(dir / "qc" / "niivue.umd.js", *js);
      has_viewer = true;
    }
  }
  if (!has_viewer) p.notes.push_back("the 3-D viewer (niivue.umd.js not installed; run scripts/setup)");

  const std::string subject = subject_name(run, status, dir);
  const json& levels = at(run, "levels");
  const bool segmented = levels.is_array() && !levels.empty() && levels[0].contains("sulci");
  const std::string kind = tr.is_object()    ? "transfer"
                           : segmented       ? "segment"
                           : run.is_object() ? "surface"
                                             : "cohort";
  std::string body;
  if (run.is_object()) {  // a failed cohort subject may have none
    body += input_section(p, run);
    body += brain_section(p, run);
    body += bias_section(run);
    body += isovalue_section(p, run);
    body += hierarchy_section(p, run);
  }
  body += matching_section(p, run, tr);
  body += labels_section(p, tr, lut);
  body += hemispheres_section(p, run, tr);
  body += viewer_section(viewer, has_t1, has_viewer);
  body += label_table_section(p, lut);
  body += provenance_section(p, run, tr, status);

  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>brainmatch " +
      esc(kind) + " report: " + esc(subject) + "</title>\n<style>\n" + kReportCss +
      "</style>\n</head>\n<body>\n<header>\n<h1>brainmatch " + esc(kind) +
      " report: <span class=\"subject\">" + esc(subject) + "</span></h1>\n";
  if (status.is_object())
    html += "<p class=\"status status-" + esc(val(status, "status", "unknown")) +
            "\">cohort subject: " + esc(val(status, "status", "unknown")) + "</p>\n";
  html += "<nav>";
  for (const char* s : {"input", "brain-mask", "bias", "isovalue", "hierarchy", "matching", "labels",
                        "hemispheres", "viewer", "label-table", "provenance"}) {
    const std::string id = s;
    if (body.find("<section id=\"" + id + "\"") != std::string::npos)
      html += "<a href=\"#" + id + "\">" + id + "</a> ";
  }
  html += "</nav>\n</header>\n<main>\n" + warnings_section(run, status, p.notes) + body + "</main>\n";
  if (has_viewer) html += "<script src=\"niivue.umd.js\"></script>\n";
  if (has_t1) html += "<script src=\"report-t1.js\"></script>\n";
  html += "<script src=\"report-data.js\"></script>\n<script>\n" + std::string(kReportJs) +
          "</script>\n</body>\n</html>\n";
  write_file_atomically(dir / "qc" / "report.html", html);

  ReportSummary sum;
  sum.page = dir / "qc" / "report.html";
  sum.notes = p.notes;
  for (const char* f : {"report.html", "report-data.js", "report-t1.js", "niivue.umd.js"}) {
    std::error_code ec;
    const auto n = fs::file_size(dir / "qc" / f, ec);
    if (!ec) sum.bytes += static_cast<long long>(n);
  }
  return sum;
}

}  // namespace brainmatch::report
