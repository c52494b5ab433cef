#pragma once
//! \file The compare job (`brainmatch compare A B -o DIR`): segment two images (or read two
//! segment output folders), align A's surface onto B's and match their sulcus graphs coarse
//! to fine.
#include <filesystem>
#include <string>
#include <vector>

#include "brainmatch/matching/alignment.h"
#include "brainmatch/matching/graph_match.h"
#include "brainmatch/pipeline/segment_pipeline.h"

namespace brainmatch::pipeline {

struct CompareOptions {
  SegmentJobOptions segment;  //!< applied to both images (pictures unused)
  matching::AlignmentOptions alignment;
  matching::MatchOptions match;
};

struct CompareResult {
  SegmentResult a, b;
  matching::AlignmentResult alignment;       //!< A world -> B world, coarsest level surfaces
  std::vector<matching::GraphMatch> levels;  //!< A is the "patient" side, B the "atlas" side
  std::vector<matching::GraphSimilarity> similarity;
  double seconds = 0;
};

//! True when `p` is a folder written by `brainmatch segment` or `transfer` (it holds
//! surf/level-0.surf.gii and graph/level-0.json), which compare reads instead of segmenting.
bool is_segment_folder(const std::filesystem::path& p);

//! Segments both inputs (images; segment or transfer output folders are read back instead,
//! curvature recomputed from their surfaces), aligns A's coarsest surface onto B's and
//! matches the graphs of every level coarse to fine. Both must have as many levels
//! (InvalidInputError otherwise).
CompareResult run_compare(const std::filesystem::path& a, const std::filesystem::path& b,
                          const CompareOptions& o);

//! Writes DIR/match/level-K.tsv (a_node, b_node, cost, residual_mm, then both centroids in
//! their own world mm: a_x a_y a_z b_x b_y b_z), DIR/similarity.tsv (one
//! row per level) and DIR/similarity.json (the same, the inputs, the alignment and every
//! start), each atomically.
void write_compare_outputs(const std::filesystem::path& dir, const CompareResult& r,
                           const std::string& command_line);

}  // namespace brainmatch::pipeline
