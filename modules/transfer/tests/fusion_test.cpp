// Multi-atlas fusion with known answers: hand-made votes on a triangulated grid.
#include "brainmatch/transfer/fusion.h"

#include <gtest/gtest.h>

#include "brainmatch/core/error.h"
#include "brainmatch/mesh/adjacency.h"
#include "brainmatch/testing/shapes.h"
#include "brainmatch/transfer/transfer.h"

using namespace brainmatch;

namespace {

mesh::TriangleMesh grid(int n) { return shapes::grid_mesh(n); }

// One atlas's vote: per vertex, `label(v)` with share `main` and (when main < 1) label 9 with
// the rest.
template <class F>
transfer::LabelVotes votes(std::size_t n, F label, double main = 1.0) {
  transfer::LabelVotes v;
  v.offsets.push_back(0);
  for (std::size_t i = 0; i < n; ++i) {
    const int l = label(i);
    v.labels.push_back(l);
    v.shares.push_back(main);
    if (main < 1) {
      v.labels.push_back(9);
      v.shares.push_back(1 - main);
    }
    v.best.push_back(main >= 0.5 ? l : 9);
    v.offsets.push_back(static_cast<int>(v.labels.size()));
  }
  return v;
}

}  // namespace

// Left half label 1, right half 2; every atlas votes the same with all its weight: the fused
// labels are the truth and the confidence is 1 everywhere.
TEST(Fusion, AgreeingAtlasesGiveTheirLabelsWithConfidenceOne) {
  const auto m = grid(12);
  const auto truth = [](std::size_t v) { return v % 12 < 6 ? 1 : 2; };
  const auto a = votes(m.vertices.size(), truth);
  for (const auto method : {transfer::FusionMethod::kWeighted, transfer::FusionMethod::kMajority}) {
    transfer::FusionOptions o;
    o.method = method;
    const auto f = transfer::fuse_surface_labels(m, {&a, &a, &a}, {}, o);
    for (std::size_t v = 0; v < m.vertices.size(); ++v) {
      ASSERT_EQ(f.labels[v], truth(v)) << "vertex " << v;
      ASSERT_FLOAT_EQ(f.confidence[v], 1.0f) << "vertex " << v;
    }
  }
}

// Fusing copies of one atlas gives exactly that atlas's labels, and its vote share as the confidence.
TEST(Fusion, CopiesOfOneAtlasGiveItsSmoothedLabels) {
  const auto m = grid(12);
  const auto a = votes(m.vertices.size(), [](std::size_t v) { return 1 + static_cast<int>(v % 5 == 0); }, 0.7);
  const auto single = transfer::smooth_vertex_labels(m, a.best, 3);
  const auto f = transfer::fuse_surface_labels(m, {&a, &a}, {}, {});
  EXPECT_EQ(f.labels, single);
  for (std::size_t v = 0; v < m.vertices.size(); ++v) {
    if (f.labels[v] == a.best[v]) {
      EXPECT_NEAR(f.confidence[v], 0.7, 1e-6);
    }
  }
}

// With the vote diffused before the winners, copies of one atlas still give that atlas's
// (diffused, smoothed) labels: what the single-atlas transfer does with the same passes.
TEST(Fusion, CopiesOfOneAtlasGiveItsDiffusedLabels) {
  const auto m = grid(12);
  const auto a = votes(
      m.vertices.size(), [](std::size_t v) { return 1 + static_cast<int>(v % 5 == 0); }, 0.7);
  transfer::FusionOptions o;
  o.diffusion_passes = 3;
  const auto diffused = transfer::diffuse_label_votes(mesh::build_adjacency(m), a, 3);
  EXPECT_NE(diffused.best, a.best);  // the scattered 2s follow their patches
  const auto single = transfer::smooth_vertex_labels(m, diffused.best, 3);
  EXPECT_EQ(transfer::fuse_surface_labels(m, {&a, &a, &a}, {}, o).labels, single);
  // The caller's adjacency of the same surface gives the same labels, for either method.
  const auto adjacency = mesh::build_adjacency(m);
  EXPECT_EQ(transfer::fuse_surface_labels(m, {&a, &a, &a}, {}, o, &adjacency).labels, single);
  o.method = transfer::FusionMethod::kMajority;
  EXPECT_EQ(transfer::fuse_surface_labels(m, {&a, &a, &a}, {}, o, &adjacency).labels,
            transfer::fuse_surface_labels(m, {&a, &a, &a}, {}, o).labels);
}

// Diffusion: a vertex whose own vote is split (0.4 for its patch's label 1, 0.6 for 2) in a
// patch that votes 1 with all its weight follows the patch after one pass; its share of 2 is
// 0.6 / (1 + its degree). Shares still sum to 1, labels stay ascending, zero passes change
// nothing, and 1 and 2 threads give the same bytes.
TEST(Fusion, DiffusedVotesFollowThePatch) {
  const auto m = grid(9);
  const auto adj = mesh::build_adjacency(m);
  const std::size_t n = m.vertices.size(), centre = 4 * 9 + 4;
  transfer::LabelVotes a = votes(n, [](std::size_t) { return 1; });
  {  // the centre votes 2 with 0.6: rebuild its row
    transfer::LabelVotes b;
    b.offsets.push_back(0);
    for (std::size_t v = 0; v < n; ++v) {
      if (v == centre) {
        b.labels.insert(b.labels.end(), {1, 2});
        b.shares.insert(b.shares.end(), {0.4, 0.6});
      } else {
        b.labels.push_back(1);
        b.shares.push_back(1.0);
      }
      b.best.push_back(v == centre ? 2 : 1);
      b.offsets.push_back(static_cast<int>(b.labels.size()));
    }
    a = b;
  }
  const auto same = transfer::diffuse_label_votes(adj, a, 0);
  EXPECT_EQ(same.best, a.best);
  EXPECT_EQ(same.shares, a.shares);
  const auto d1 = transfer::diffuse_label_votes(adj, a, 1);
  EXPECT_EQ(d1.best[centre], 1);
  const int c = static_cast<int>(centre);
  ASSERT_EQ(d1.offsets[c + 1] - d1.offsets[c], 2);
  EXPECT_EQ(d1.labels[d1.offsets[c] + 1], 2);
  EXPECT_NEAR(d1.shares[d1.offsets[c] + 1], 0.6 / (1 + adj.degree(c)), 1e-12);
  const auto d3 = transfer::diffuse_label_votes(adj, a, 3, 1),
             d3t = transfer::diffuse_label_votes(adj, a, 3, 2);
  EXPECT_EQ(d3.offsets, d3t.offsets);
  EXPECT_EQ(d3.labels, d3t.labels);
  EXPECT_EQ(d3.shares, d3t.shares);
  for (std::size_t v = 0; v < n; ++v) {
    double sum = 0;
    for (int i = d3.offsets[v]; i < d3.offsets[v + 1]; ++i) {
      sum += d3.shares[i];
      if (i > d3.offsets[v]) {
        EXPECT_LT(d3.labels[i - 1], d3.labels[i]);
      }
    }
    EXPECT_NEAR(sum, 1.0, 1e-12) << "vertex " << v;
    EXPECT_EQ(d3.best[v], 1) << "vertex " << v;
  }
  transfer::LabelVotes bad = a;
  bad.best.pop_back();
  EXPECT_THROW(transfer::diffuse_label_votes(adj, bad, 1), InvalidInputError);
}

// Two right atlases outvote a wrong one in its wrong patch; the confidence there is the right
// atlases' share, 2/3 with equal weights. With local fit weights that favour the wrong atlas
// tenfold in the patch, it wins there: the weights are used.
TEST(Fusion, TwoRightAtlasesOutvoteAWrongOneAndWeightsCount) {
  const int n = 16;
  const auto m = grid(n);
  const auto truth = [n](std::size_t v) { return static_cast<int>(v % n) < n / 2 ? 1 : 2; };
  const auto in_patch = [n](std::size_t v) {
    const int x = static_cast<int>(v % n), y = static_cast<int>(v / n);
    return x >= 2 && x < 6 && y >= 4 && y < 10;
  };
  const auto right = votes(m.vertices.size(), truth);
  const auto wrong = votes(m.vertices.size(), [&](std::size_t v) { return in_patch(v) ? 3 : truth(v); });
  for (const auto method : {transfer::FusionMethod::kWeighted, transfer::FusionMethod::kMajority}) {
    transfer::FusionOptions o;
    o.method = method;
    const auto f = transfer::fuse_surface_labels(m, {&right, &wrong, &right}, {}, o);
    for (std::size_t v = 0; v < m.vertices.size(); ++v) {
      ASSERT_EQ(f.labels[v], truth(v)) << "vertex " << v;
      if (in_patch(v)) {
        ASSERT_NEAR(f.confidence[v], 2.0 / 3.0, 1e-6);
      }
    }
  }
  std::vector<std::vector<double>> w(3, std::vector<double>(m.vertices.size(), 1.0));
  for (std::size_t v = 0; v < m.vertices.size(); ++v)
    if (in_patch(v)) w[1][v] = 10.0;
  const auto f = transfer::fuse_surface_labels(m, {&right, &wrong, &right}, w, {});
  int wrong_wins = 0, patch = 0;
  for (std::size_t v = 0; v < m.vertices.size(); ++v) {
    if (!in_patch(v)) continue;
    ++patch;
    wrong_wins += f.labels[v] == 3 ? 1 : 0;
  }
  EXPECT_GE(wrong_wins, patch / 2);  // the patch border may smooth away
}

TEST(Fusion, RefusesMismatchedInputs) {
  const auto m = grid(4);
  const auto a = votes(m.vertices.size(), [](std::size_t) { return 1; });
  const auto short_votes = votes(3, [](std::size_t) { return 1; });
  EXPECT_THROW(transfer::fuse_surface_labels(m, {}, {}, {}), InvalidInputError);
  EXPECT_THROW(transfer::fuse_surface_labels(m, {&a, &short_votes}, {}, {}), InvalidInputError);
  EXPECT_THROW(transfer::fuse_surface_labels(m, {&a, &a}, {std::vector<double>(2, 1.0)}, {}), InvalidInputError);
  const auto other = mesh::build_adjacency(grid(5));
  EXPECT_THROW(transfer::fuse_surface_labels(m, {&a, &a}, {}, {}, &other), InvalidInputError);
}

// The local fit: the identity map of a surface onto itself has normal agreement 1 and distance
// 0 everywhere (weight e^normal_weight); a map that turns the surface over (normals reversed)
// weighs less, and one that leaves it 3 mm apart less again.
TEST(Fusion, LocalFitFavoursMapsThatLayTheSurfaceOnTheAtlas) {
  const auto m = grid(10);
  const std::vector<Eigen::Vector3d> up(m.vertices.size(), Eigen::Vector3d::UnitZ());
  const std::vector<Eigen::Vector3d> down(m.vertices.size(), -Eigen::Vector3d::UnitZ());
  transfer::FitOptions o;
  o.patch_passes = 3;
  matching::DeformationGraph identity;
  const auto same = transfer::local_fit({m, up}, identity, {m, up}, o);
  const auto flipped = transfer::local_fit({m, up}, identity, {m, down}, o);
  mesh::TriangleMesh apart = m;
  for (auto& x : apart.vertices) x.z() += 3.0;
  const auto away = transfer::local_fit({m, up}, identity, {apart, up}, o);
  for (std::size_t v = 0; v < m.vertices.size(); ++v) {
    ASSERT_NEAR(same[v], std::exp(o.normal_weight), 1e-9);
    ASSERT_NEAR(flipped[v], std::exp(-o.normal_weight), 1e-9);
    ASSERT_NEAR(away[v], std::exp(o.normal_weight - 3.0 * o.distance_weight), 1e-9);
  }
}
