#pragma once
//! \file The QC report: `qc/report.html` of one output folder (transfer, segment, a cohort
//! subject) and `group/index.html` of a cohort, built from the files the run wrote, so that
//! `brainmatch report DIR` and the run itself give the same page. Readable offline (file://):
//! images by relative path, the viewer's data in `<script>` files (Chromium refuses fetch() of
//! file:// URLs), niivue copied beside the page.
#include <filesystem>
#include <string>
#include <vector>

#include "brainmatch/volume/volume.h"

namespace brainmatch::report {

//! Where the report's viewer comes from.
struct ReportOptions {
  //! niivue's UMD bundle (niivue.umd.js, installed by scripts/setup), copied into qc/ beside
  //! the page. Empty or missing: the page says so and shows no 3-D viewer.
  std::filesystem::path viewer_script;
};

//! What write_subject_report() wrote and found.
struct ReportSummary {
  std::filesystem::path page;      //!< DIR/qc/report.html
  std::vector<std::string> notes;  //!< what the page lacks and why (missing files, no viewer)
  long long bytes = 0;             //!< of the report's own files (page, data, viewer copy)
};

//! Writes DIR/qc/report.html, DIR/qc/report-data.js (label map, LUT and a coarse labelled
//! surface, base64) and DIR/qc/niivue.umd.js from what DIR holds: run.json, transfer.json,
//! brainmatch-status.json (a cohort subject: its status and error at the top), stats.tsv,
//! labels/, label/, surf/, match/ and the qc/ pictures. The T1 comes from DIR/qc/report-t1.js
//! (write_viewer_t1) and, when that is missing, from run.json's input if it can still be read.
//! Same folder, same bytes. IoError when DIR cannot be written; InvalidInputError when DIR is
//! not a brainmatch output (no run.json and no brainmatch-status.json).
ReportSummary write_subject_report(const std::filesystem::path& dir, const ReportOptions& options = {});

//! The viewer's copy of the T1 (DIR/qc/report-t1.js): the image as a uint8 NIfTI (grey window
//! from the minimum to the 99.5th percentile of the voxels above it), cropped to the box of
//! `region`'s non-zero voxels (on the image's grid; the brain mask) with a 6-voxel margin when
//! given, gzip level 1, base64 in a script that sets window.BRAINMATCH_T1. Its header places
//! it in the world as the image is (the viewer lays the label map over it by world position).
//! Same image, same bytes.
std::string encode_viewer_t1(const volume::Volume& t1, const volume::Volume* region = nullptr);

//! Writes encode_viewer_t1(t1) to DIR/qc/report-t1.js (atomically).
void write_viewer_t1(const std::filesystem::path& dir, const volume::Volume& t1);

//! One subject of a cohort, as the index lists it.
struct CohortRow {
  std::string id;                //!< subject id (sub-XX[_ses-YY])
  std::filesystem::path folder;  //!< relative to the cohort folder
  std::string status;            //!< complete, failed, stale, missing
  double seconds = -1;           //!< < 0: not known
  double peak_memory_mb = -1;    //!< < 0: not known
  std::string error;
};

//! Writes OUT/group/index.html: one row per subject (status, time, memory, the share of coarse
//! patient sulci matched and the mean label confidence read from its transfer.json, a
//! thumbnail, a link to its qc/report.html), sortable; failed subjects and outliers (a
//! figure more than 3 scaled median absolute deviations from the median, with at least four
//! subjects) marked; then the graph-similarity heat map (group/graph_similarity.png) and
//! the table of group/graph_similarity.tsv coloured cell by cell.
void write_cohort_index(const std::filesystem::path& out, const std::vector<CohortRow>& rows);

}  // namespace brainmatch::report
