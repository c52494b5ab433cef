// Sulcus segmentation against phantoms with planted sulci (brainmatch phantom): the surface job
// runs on the written T1 exactly as the command line does, then the segmentation; nodes of
// the coarsest graph are matched to planted sulci by nearest centroid.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "brainmatch/phantom/phantom.h"
#include "brainmatch/pipeline/surface_pipeline.h"
#include "brainmatch/segmentation/segmentation.h"
#include "brainmatch/testing/scratch.h"

using namespace brainmatch;
namespace fs = std::filesystem;

namespace {

struct Case {
  std::uint64_t seed;
  int sulci;
  double noise;
  double voxel_mm;
};

struct Outcome {
  int planted = 0, nodes = 0, found_once = 0;
  bool exact = false;        // K nodes, each planted sulcus matched by exactly one node
  bool edges_exact = false;  // graph edges = planted neighbour pairs
  int edge_true = 0, edge_false = 0, edge_missed = 0;
  std::vector<double> centroid_errors;  // of the planted sulci found exactly once
  bool all_fine_have_parents = true;
};

Outcome run_case(const Case& c, const segmentation::SegmentOptions& options = {}, double tissue_floor = -1) {
  phantom::PhantomOptions po;
  po.seed = c.seed;
  po.sulci = c.sulci;
  po.noise = c.noise;
  po.voxel_mm = c.voxel_mm;
  po.bias = 0.05;
  const auto ph = phantom::make_phantom(po);
  const fs::path dir = brainmatch::testing::scratch_path("segment_phantom_" + std::to_string(c.seed));
  phantom::write_phantom(dir, ph, po);
  pipeline::SurfaceOptions so;
  so.quiet = true;
  if (tissue_floor >= 0) so.isovalue.tissue_floor = tissue_floor;
  const auto surface = pipeline::run_surface(dir / "t1.nii.gz", so);
  const auto seg = segmentation::segment_hierarchy(surface.hierarchy, options);
  fs::remove_all(dir);

  Outcome o;
  o.planted = c.sulci;
  const auto& coarse = seg.levels.back();
  o.nodes = static_cast<int>(coarse.nodes.size());
  std::vector<int> match(coarse.nodes.size());
  std::map<int, std::vector<int>> nodes_of;
  for (std::size_t i = 0; i < coarse.nodes.size(); ++i) {
    int best = 0;
    for (int s = 1; s < c.sulci; ++s) {
      if ((coarse.nodes[i].centroid - ph.sulci[s].centroid).norm() <
          (coarse.nodes[i].centroid - ph.sulci[best].centroid).norm()) {
        best = s;
      }
    }
    match[i] = best + 1;
    nodes_of[best + 1].push_back(static_cast<int>(i));
  }
  for (const auto& [id, nodes] : nodes_of) {
    if (nodes.size() != 1) continue;
    ++o.found_once;
    o.centroid_errors.push_back((coarse.nodes[nodes[0]].centroid - ph.sulci[id - 1].centroid).norm());
  }
  o.exact = o.nodes == c.sulci && o.found_once == c.sulci;
  std::set<std::pair<int, int>> truth, got;
  for (const auto& s : ph.sulci)
    for (int n : s.neighbours) truth.insert(std::minmax(s.id, n));
  for (const auto& e : coarse.edges) {
    const int a = match[e.a - 1], b = match[e.b - 1];
    if (a != b) got.insert(std::minmax(a, b));
  }
  for (const auto& e : got) (truth.count(e) ? o.edge_true : o.edge_false)++;
  for (const auto& e : truth) o.edge_missed += got.count(e) ? 0 : 1;
  o.edges_exact = got == truth;
  for (std::size_t k = 0; k + 1 < seg.levels.size(); ++k) {
    for (const auto& n : seg.levels[k].nodes)
      o.all_fine_have_parents = o.all_fine_have_parents && n.parent > 0;
  }
  std::printf(
      "seed %llu K=%d noise %.2f voxel %.1f mm: %d nodes, %d found once, exact %d, edges exact %d "
      "(%d true, %d false, %d missed), worst centroid %.2f mm\n",
      static_cast<unsigned long long>(c.seed), c.sulci, c.noise, c.voxel_mm, o.nodes, o.found_once, o.exact,
      o.edges_exact, o.edge_true, o.edge_false, o.edge_missed,
      o.centroid_errors.empty() ? 0.0
                                : *std::max_element(o.centroid_errors.begin(), o.centroid_errors.end()));
  return o;
}

}  // namespace

// Exact on every phantom (K nodes, every centroid within 2 mm, edges exactly the planted
// neighbours). Seed 11 (K = 30) carries a narrow branch that the coarsest level splits from
// its groove near the junction (merged again because the finest level's regions touch,
// `merge_touching_mm`); seed 19 (K = 28) carries a shallow dimple at a groove's tip and a
// split narrow groove (dropped by `min_sulcus_depth_mm`, merged by the touching rule). A
// node is the concave region (the paper's sulcus), so the truth is the centroid of the
// groove's concave part, floor and lower walls (PlantedSulcus::centroid; measured: median
// 0.50 mm, worst under 2 mm; against the bank-inclusive basin the worst was 2.02 mm).
TEST(SegmentPhantom, CoarseGraphRecoversPlantedSulciAndNeighbours) {
  const std::vector<Case> cases = {{1, 6, 0.0, 1.5},   {2, 12, 0.03, 1.5},  {3, 20, 0.05, 1.2},
                                   {7, 20, 0.02, 1.5}, {9, 25, 0.03, 1.5},  {11, 30, 0.0, 1.5},
                                   {6, 12, 0.05, 2.0}, {12, 16, 0.02, 1.8}, {19, 28, 0.0, 1.5}};
  int exact = 0, edges_exact = 0, planted = 0, found = 0, edge_true = 0, edge_false = 0, edge_missed = 0;
  std::vector<double> errors;
  for (const auto& c : cases) {
    const Outcome o = run_case(c);
    EXPECT_TRUE(o.all_fine_have_parents) << "seed " << c.seed;
    EXPECT_LE(std::abs(o.nodes - o.planted), 1) << "seed " << c.seed;
    exact += o.exact ? 1 : 0;
    edges_exact += o.edges_exact ? 1 : 0;
    planted += o.planted;
    found += o.found_once;
    edge_true += o.edge_true;
    edge_false += o.edge_false;
    edge_missed += o.edge_missed;
    errors.insert(errors.end(), o.centroid_errors.begin(), o.centroid_errors.end());
  }
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2];
  const double p90 = errors[errors.size() * 9 / 10];
  const double within2 =
      static_cast<double>(std::count_if(errors.begin(), errors.end(), [](double e) { return e <= 2.0; })) /
      static_cast<double>(errors.size());
  std::printf(
      "phantoms exact %d/%zu, edges exact %d/%zu, planted found once %d/%d, centroid median %.2f mm, "
      "p90 %.2f mm, within 2 mm %.1f %%, edges %d true %d false %d missed\n",
      exact, cases.size(), edges_exact, cases.size(), found, planted, median, p90, 100 * within2, edge_true,
      edge_false, edge_missed);
  EXPECT_GE(static_cast<double>(found) / planted, 0.95);
  EXPECT_EQ(exact, static_cast<int>(cases.size()));
  EXPECT_EQ(edges_exact, static_cast<int>(cases.size()));
  EXPECT_LT(median, 1.0);
  EXPECT_EQ(within2, 1.0);
  EXPECT_LE(errors.back(), 2.0);
  EXPECT_GE(edge_true, 0.85 * (edge_true + edge_missed));
  EXPECT_LE(edge_false, 2);
}

// Without the two corrections by the finest level, seed 11's narrow branch stays split
// from its groove (31 nodes for 30) and seed 19 keeps a dimple and a split groove (30
// for 28): the corrections are what makes the graphs exact. These surfaces are the ones of
// the plain 2-class white isovalue (tissue floor 0), on which the cases were found; with the
// tissue floor these two seeds happen to come out exact without the corrections.
TEST(SegmentPhantom, WithoutTheFinestLevelCorrectionsCoarseSplitsRemain) {
  segmentation::SegmentOptions options;
  options.merge_touching_mm = 0;
  options.min_sulcus_depth_mm = 0;
  const Outcome a = run_case({11, 30, 0.0, 1.5}, options, 0.0);
  EXPECT_EQ(a.nodes, 31);
  EXPECT_FALSE(a.exact);
  const Outcome b = run_case({19, 28, 0.0, 1.5}, options, 0.0);
  EXPECT_EQ(b.nodes, 30);
  EXPECT_FALSE(b.exact);
}

// The split branch of seed 11 also shows as a deep pass at the coarsest level: its two
// halves meet 3.0 mm below the convex hull, distinct planted sulci at most 0.96 mm below it
// (the phantoms above), so merging the coarsest level's sulci across passes deeper than
// 2 mm (off by default: it does not transfer to real brains) joins it as well.
TEST(SegmentPhantom, MergingDeepPassesJoinsASplitBranch) {
  segmentation::SegmentOptions options;
  options.merge_touching_mm = 0;
  options.merge_pass_depth_mm = 2.0;
  const Outcome o = run_case({11, 30, 0.0, 1.5}, options, 0.0);  // the split surface, as above
  EXPECT_TRUE(o.exact);
  EXPECT_TRUE(o.edges_exact);
  EXPECT_TRUE(o.all_fine_have_parents);
}
