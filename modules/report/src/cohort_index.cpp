// group/index.html of a cohort: one row per subject with its QC figures, and the graph
// similarity of every pair.
#include <algorithm>
#include <cmath>

#include "brainmatch/core/atomic_file.h"
#include "brainmatch/core/colour.h"
#include "brainmatch/core/version.h"
#include "brainmatch/report/report.h"
#include "folder.h"

namespace brainmatch::report {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace detail;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Per value: more than 3 scaled median absolute deviations from the median (NaN never; fewer
// than four finite values: none).
std::vector<bool> outliers(const std::vector<double>& values) {
  std::vector<double> finite;
  for (double v : values)
    if (std::isfinite(v)) finite.push_back(v);
  std::vector<bool> out(values.size(), false);
  if (finite.size() < 4) return out;
  const double m = median(finite);
  std::vector<double> dev;
  for (double v : finite) dev.push_back(std::abs(v - m));
  const double mad = 1.4826 * median(dev);
  for (std::size_t i = 0; i < values.size(); ++i)
    out[i] =
        std::isfinite(values[i]) && std::abs(values[i] - m) > 3 * std::max(mad, 1e-9 * std::abs(m) + 1e-12);
  return out;
}

struct Figures {
  double share = NAN, confidence = NAN;
};

Figures figures(const fs::path& dir, std::vector<std::string>* notes) {
  Figures f;
  const json tr = read_json(dir / "transfer.json", notes);
  const json run = read_json(dir / "run.json", notes);
  if (tr.is_object()) {
    if (tr.contains("mean_vertex_confidence") && tr["mean_vertex_confidence"].is_number())
      f.confidence = tr["mean_vertex_confidence"].get<double>();
    const json& levels =
        tr.contains("atlases") && !tr["atlases"].empty() ? tr["atlases"][0]["levels"] : tr["levels"];
    if (levels.is_array() && !levels.empty() && run.is_object() && run.contains("levels") &&
        run["levels"].is_array() && !run["levels"].empty()) {
      const double sulci = run["levels"].back().value("sulci", 0.0);
      if (sulci > 0) f.share = levels.back().value("matched", 0.0) / sulci;
    }
  }
  return f;
}

std::string cell(double v, int digits, bool outlier, const std::string& unit = "") {
  return std::string("<td") +
         (outlier ? " class=\"outlier\" title=\"outlier: beyond 3 scaled MAD of the median\"" : "") + ">" +
         (std::isfinite(v) ? num(v, digits) + unit : std::string("n/a")) + "</td>";
}

}  // namespace

void write_cohort_index(const fs::path& out, const std::vector<CohortRow>& rows) {
  std::vector<std::string> notes;
  std::vector<Figures> fig;
  std::vector<double> seconds, memory, share, confidence;
  for (const auto& r : rows) {
    fig.push_back(r.status == "complete" ? figures(out / r.folder, &notes) : Figures{});
    seconds.push_back(r.seconds >= 0 && r.status == "complete" ? r.seconds : NAN);
    memory.push_back(r.peak_memory_mb >= 0 && r.status == "complete" ? r.peak_memory_mb : NAN);
    share.push_back(fig.back().share);
    confidence.push_back(fig.back().confidence);
  }
  const auto out_s = outliers(seconds), out_m = outliers(memory), out_sh = outliers(share),
             out_c = outliers(confidence);
  int failed = 0, flagged = 0;
  std::string table =
      "<table class=\"data sortable\" "
      "id=\"subjects\"><thead><tr><th>subject</th><th>status</th><th>report</th>"
      "<th data-type=\"num\">seconds</th><th data-type=\"num\">peak memory (MB)</th>"
      "<th data-type=\"num\">coarse sulci matched (%)</th><th data-type=\"num\">mean confidence</th>"
      "<th>thumbnail</th><th>error</th></tr></thead><tbody>\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    const std::string folder = r.folder.generic_string();
    const bool is_failed = r.status != "complete";
    failed += is_failed;
    const bool outlier = out_s[i] || out_m[i] || out_sh[i] || out_c[i];
    flagged += outlier;
    table += "<tr class=\"" +
             std::string(is_failed ? "failed"
                         : outlier ? "outlying"
                                   : "ok") +
             "\"><td>" + esc(r.id) + "</td><td>" + esc(r.status) + (outlier ? " (outlier)" : "") +
             "</td><td>";
    table += fs::exists(out / r.folder / "qc" / "report.html")
                 ? "<a href=\"../" + esc(folder) + "/qc/report.html\">report</a>"
                 : std::string("none");
    table += "</td>" + cell(seconds[i], 1, out_s[i]) + cell(memory[i], 0, out_m[i]) +
             cell(100 * share[i], 1, out_sh[i]) + cell(confidence[i], 3, out_c[i]) + "<td>";
    if (fs::exists(out / r.folder / "qc" / "thumbnail.png"))
      table += "<a href=\"../" + esc(folder) + "/qc/report.html\"><img class=\"thumb\" src=\"../" +
               esc(folder) + "/qc/thumbnail.png\" alt=\"" + esc(r.id) + "\"></a>";
    table += "</td><td>" + esc(r.error) + "</td></tr>\n";
  }
  table += "</tbody></table>\n";

  // The similarity matrix as a table coloured cell by cell (viridis, as the picture).
  std::string matrix;
  const auto m = read_tsv(out / "group" / "graph_similarity.tsv");
  if (m.size() > 1) {
    matrix = "<table class=\"data matrix\"><thead><tr>";
    for (const auto& h : m[0]) matrix += "<th>" + esc(h) + "</th>";
    matrix += "</tr></thead><tbody>\n";
    for (std::size_t r = 1; r < m.size(); ++r) {
      matrix += "<tr>";
      for (std::size_t c = 0; c < m[r].size(); ++c) {
        if (c == 0) {
          matrix += "<th>" + esc(m[r][c]) + "</th>";
          continue;
        }
        double v = NAN;
        try {
          v = std::stod(m[r][c]);
        } catch (const std::exception&) {
        }
        const Rgb bg = viridis(v);
        const bool dark = (bg.r * 299 + bg.g * 587 + bg.b * 114) / 1000 < 128;
        matrix += "<td style=\"background:" + hex_colour(bg.r, bg.g, bg.b) +
                  ";color:" + (dark ? "#fff" : "#000") + "\">" + esc(m[r][c]) + "</td>";
      }
      matrix += "</tr>\n";
    }
    matrix += "</tbody></table>\n";
  }

  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<title>brainmatch cohort index</title>\n<style>\n" +
      std::string(kReportCss) +
      "</style>\n</head>\n<body>\n<header>\n<h1>brainmatch cohort: " + std::to_string(rows.size()) +
      " subjects</h1>\n<nav><a href=\"#subjects-section\">subjects</a> "
      "<a href=\"#similarity\">graph similarity</a></nav>\n</header>\n<main>\n";
  html += std::string("<section id=\"warnings\" class=\"") + (failed + flagged > 0 ? "warn" : "ok") + "\">\n";
  html += failed + flagged > 0
              ? "<h2>" + std::to_string(failed) + " not complete, " + std::to_string(flagged) +
                    " outlying</h2>\n<p>Rows in red did not complete (the error is in the last "
                    "column and at the top of their report); yellow cells are outliers (more "
                    "than 3 scaled median absolute deviations from the cohort's median).</p>\n"
              : std::string("<p>Every subject is complete; no outliers.</p>\n");
  for (const auto& n : notes) html += "<p class=\"notes\">" + esc(n) + "</p>\n";
  html +=
      "</section>\n<section id=\"subjects-section\"><h2>Subjects</h2>\n<p>Click a column to sort. Group "
      "tables: "
      "<a href=\"summary.tsv\">summary.tsv</a>, <a href=\"label_stats.tsv\">label_stats.tsv</a>.</p>\n" +
      table + "</section>\n";
  html +=
      "<section id=\"similarity\"><h2>Graph similarity of the coarse sulcus graphs</h2>\n<p>Similarity = 1 − "
      "edit distance of the matched coarse sulcus graphs (unitless, 0 to 1; 1 on the diagonal), as "
      "<code>brainmatch compare</code> measures it; every pair in <a href=\"graph_similarity_pairs.tsv\">"
      "graph_similarity_pairs.tsv</a>.</p>\n";
  if (fs::exists(out / "group" / "graph_similarity.png"))
    html +=
        "<figure><img src=\"graph_similarity.png\" alt=\"graph similarity heat map\"><figcaption>Heat map "
        "(viridis: 0 dark, 1 yellow), subject ids on both axes.</figcaption></figure>\n";
  html += matrix + "</section>\n<p class=\"notes\">brainmatch " + esc(version()) +
          "</p>\n</main>\n<script>\n" + std::string(kReportJs) + "</script>\n</body>\n</html>\n";
  fs::create_directories(out / "group");
  write_file_atomically(out / "group" / "index.html", html);
}

}  // namespace brainmatch::report
