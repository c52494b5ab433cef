// Global alignment and sulcus-node matching: the assignment solver against brute force,
// the ICP against a known similarity (30 degrees, scale, shift), and the coarse-level node
// matching between phantoms of the same anatomy seen through different deformations, grids
// and noise, against the planted ground truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <numeric>
#include <random>

#include "brainmatch/core/error.h"
#include "brainmatch/curvature/curvature.h"
#include "brainmatch/matching/alignment.h"
#include "brainmatch/matching/deformation.h"
#include "brainmatch/matching/graph_match.h"
#include "brainmatch/phantom/phantom.h"
#include "brainmatch/pipeline/surface_pipeline.h"
#include "brainmatch/segmentation/segmentation.h"
#include "brainmatch/testing/phantom_subject.h"
#include "brainmatch/testing/shapes.h"

using namespace brainmatch;
namespace fs = std::filesystem;

TEST(Assignment, MatchesBruteForceOnRandomMatrices) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 10);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 6;
    std::vector<double> c(n * n);
    for (auto& x : c) x = u(rng);
    const auto col = matching::solve_assignment(c, n);
    double got = 0;
    for (int i = 0; i < n; ++i) got += c[i * n + col[i]];
    std::vector<int> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    double best = 1e300;
    do {
      double s = 0;
      for (int i = 0; i < n; ++i) s += c[i * n + perm[i]];
      best = std::min(best, s);
    } while (std::next_permutation(perm.begin(), perm.end()));
    EXPECT_NEAR(got, best, 1e-9);
    std::vector<int> sorted(col);
    std::sort(sorted.begin(), sorted.end());
    for (int i = 0; i < n; ++i) EXPECT_EQ(sorted[i], i);
  }
}

TEST(Similarity, InverseUndoesApply) {
  matching::Similarity s;
  s.rotation = shapes::rotation(33, {1, 2, 3});
  s.scale = 1.13;
  s.translation = {4, -7, 12};
  const Eigen::Vector3d x(10, 20, -5);
  EXPECT_LT((s.inverse().apply(s.apply(x)) - x).norm(), 1e-12);
  const Eigen::Vector3d by_matrix = (s.matrix() * x.homogeneous()).head<3>();
  EXPECT_LT((by_matrix - s.apply(x)).norm(), 1e-9)
      << "matrix() maps x to " << by_matrix.transpose() << ", apply() to " << s.apply(x).transpose();
  const matching::Similarity back = matching::Similarity::from_matrix(s.matrix());
  EXPECT_NEAR(back.scale, 1.13, 1e-12);
  EXPECT_LT((back.apply(x) - s.apply(x)).norm(), 1e-9);
  Eigen::Matrix4d sheared = s.matrix();
  sheared(0, 1) += 0.2;
  EXPECT_THROW(matching::Similarity::from_matrix(sheared), InvalidInputError);
  Eigen::Matrix4d mirrored = s.matrix();
  mirrored.col(0) *= -1;
  EXPECT_THROW(matching::Similarity::from_matrix(mirrored), InvalidInputError);
}

namespace {

using Subject = brainmatch::testing::PhantomSubject;

Subject make_subject(const phantom::PhantomOptions& po, const std::string& tag) {
  return brainmatch::testing::make_phantom_subject(po, "bm_matching_" + tag);
}

matching::OrientedPoints oriented(const mesh::TriangleMesh& m, const curvature::Curvature& c) {
  return {m.vertices, c.normals};
}

// Planted sulcus (1-based) nearest to each coarse node's centroid.
std::vector<int> planted_of(const Subject& s) {
  std::vector<int> out;
  for (const auto& n : s.seg.levels.back().nodes) {
    int best = 0;
    for (std::size_t k = 1; k < s.ph.sulci.size(); ++k) {
      if ((n.centroid - s.ph.sulci[k].centroid).norm() < (n.centroid - s.ph.sulci[best].centroid).norm())
        best = static_cast<int>(k);
    }
    out.push_back(best + 1);
  }
  return out;
}

// The phantom's white surface (fixed) and the same surface moved by `truth` (30 degrees about
// an oblique axis, scale 1.08, 15 mm shift).
struct MovedPhantom {
  matching::Similarity truth;
  matching::OrientedPoints fixed, moving;
};

MovedPhantom moved_phantom() {
  phantom::PhantomOptions po;
  po.seed = 5;
  po.sulci = 12;
  const auto ph = phantom::make_phantom(po);
  const auto c = curvature::compute_curvature(ph.white_surface);
  MovedPhantom m;
  m.truth.rotation = shapes::rotation(30, {1, -2, 1});
  m.truth.scale = 1.08;
  m.truth.translation = {15, -6, 9};
  m.fixed = oriented(ph.white_surface, c);
  m.moving = m.fixed;
  for (std::size_t i = 0; i < m.moving.points.size(); ++i) {
    m.moving.points[i] = m.truth.apply(m.fixed.points[i]);
    m.moving.normals[i] = m.truth.apply_direction(m.fixed.normals[i]);
  }
  return m;
}

}  // namespace

// The phantom's white surface moved by a known similarity (30 degrees about an oblique axis,
// scale 1.08, 15 mm shift): the alignment recovers its inverse.
TEST(Alignment, RecoversAKnownSimilarityOfAPhantomSurface) {
  const auto [truth, fixed, moving] = moved_phantom();
  const auto r = matching::align_surfaces(moving, fixed);
  const matching::Similarity want = truth.inverse();
  double worst = 0;
  for (std::size_t i = 0; i < moving.points.size(); i += 50)
    worst = std::max(worst, (r.transform.apply(moving.points[i]) - want.apply(moving.points[i])).norm());
  std::printf("alignment: %zu starts, chosen %d (score %.3f), worst point error %.3f mm, scale %.4f\n",
              r.starts.size(), r.chosen, r.starts[r.chosen].score, worst, r.transform.scale);
  EXPECT_LT(worst, 0.5);
  EXPECT_NEAR(r.transform.scale, 1 / 1.08, 2e-3);

  // From a known good guess (the truth off by 4 degrees and 3 mm) a single start suffices.
  matching::AlignmentOptions o;
  matching::Similarity guess = want;
  guess.rotation = shapes::rotation(4, {0, 1, 1}) * guess.rotation;
  guess.translation += Eigen::Vector3d(3, 0, -1);
  o.initial = guess;
  const auto g = matching::align_surfaces(moving, fixed, o);
  ASSERT_EQ(g.starts.size(), 1u);
  double worst_guess = 0;
  for (std::size_t i = 0; i < moving.points.size(); i += 50)
    worst_guess =
        std::max(worst_guess, (g.transform.apply(moving.points[i]) - want.apply(moving.points[i])).norm());
  std::printf("alignment from a guess: worst point error %.3f mm\n", worst_guess);
  EXPECT_LT(worst_guess, 0.5);
}

// The starts are scored after prune_after iterations and those behind are left there. Known
// answers from the same phantom: the scores at that point are those of a run capped there, the
// stopped starts are exactly those below the ratio, and a start that goes on ends where an
// unpruned run of the same start ends (resuming an ICP equals running it straight through).
TEST(Alignment, StartsFarBehindStopEarlyAndTheOthersEndAsWithoutPruning) {
  const auto [truth, fixed, moving] = moved_phantom();
  matching::AlignmentOptions o;
  o.samples = 800;
  o.max_iterations = 12;
  o.prune_after = 4;
  o.threads = 2;
  matching::AlignmentOptions capped = o, full = o;
  capped.max_iterations = o.prune_after;
  capped.prune_ratio = 0;
  full.prune_ratio = 0;
  const auto at4 = matching::align_surfaces(moving, fixed, capped);
  const auto unpruned = matching::align_surfaces(moving, fixed, full);
  ASSERT_EQ(at4.starts.size(), 7u);
  ASSERT_EQ(unpruned.starts.size(), 7u);
  // A ratio between the scores at 4 iterations, so that some starts stop and some go on.
  std::vector<double> s4;
  for (const auto& s : at4.starts) s4.push_back(s.score);
  const double lead = *std::max_element(s4.begin(), s4.end());
  std::vector<double> sorted(s4);
  std::sort(sorted.begin(), sorted.end());
  o.prune_ratio = 0.5 * (sorted[2] + sorted[3]) / lead;
  const auto pruned = matching::align_surfaces(moving, fixed, o);
  ASSERT_EQ(pruned.starts.size(), 7u);
  int stopped = 0;
  for (std::size_t k = 0; k < 7; ++k) {
    const auto& p = pruned.starts[k];
    const bool behind = s4[k] < o.prune_ratio * lead;
    EXPECT_EQ(p.stopped_early, behind) << "start " << k;
    if (behind) {
      ++stopped;
      EXPECT_EQ(p.iterations, at4.starts[k].iterations);
      EXPECT_EQ(p.score, s4[k]);
      EXPECT_EQ(p.transform.matrix(), at4.starts[k].transform.matrix());
    } else {
      EXPECT_EQ(p.iterations, unpruned.starts[k].iterations);
      EXPECT_EQ(p.score, unpruned.starts[k].score);
      EXPECT_EQ(p.transform.matrix(), unpruned.starts[k].transform.matrix()) << "start " << k;
    }
  }
  std::printf("pruning at ratio %.3f: %d of 7 starts stopped after %d iterations, chosen %d (unpruned %d)\n",
              o.prune_ratio, stopped, o.prune_after, pruned.chosen, unpruned.chosen);
  EXPECT_GE(stopped, 3);
  EXPECT_LE(stopped, 4);
  // The default options keep the winner here: the truth is recovered as without pruning.
  const auto r = matching::align_surfaces(moving, fixed);
  full = matching::AlignmentOptions{};
  full.prune_ratio = 0;
  const auto r_full = matching::align_surfaces(moving, fixed, full);
  EXPECT_EQ(r.transform.matrix(), r_full.transform.matrix());
  // Bad values are refused.
  o.prune_ratio = 1.5;
  EXPECT_THROW(matching::align_surfaces(moving, fixed, o), InvalidInputError);
  o.prune_ratio = 0.5;
  o.prune_after = 0;
  EXPECT_THROW(matching::align_surfaces(moving, fixed, o), InvalidInputError);
}

// Atlas: a phantom without deformation on a 1.5 mm grid. Patient: the same anatomy (seed)
// deformed by a rigid + smooth nonlinear map of up to 8 mm, on an anisotropic oblique grid,
// with noise and bias. The coarse graphs are matched after the surface alignment; a planted
// sulcus counts as matched when its atlas node and its patient node are paired.
TEST(Matching, CoarseNodesOfADeformedPhantomFindTheirPlantedCounterparts) {
  int planted = 0, correct = 0;
  for (const std::uint64_t seed : {3u, 8u, 21u}) {
    const phantom::PhantomOptions a = brainmatch::testing::atlas_phantom_options(seed);
    phantom::PhantomOptions p = brainmatch::testing::deformed_patient_options(a);
    p.bias = 0.05;
    const Subject atlas = make_subject(a, "atlas" + std::to_string(seed));
    const Subject patient = make_subject(p, "patient" + std::to_string(seed));
    ASSERT_EQ(atlas.ph.sulci.size(), patient.ph.sulci.size());
    for (std::size_t k = 0; k < atlas.ph.sulci.size(); ++k)  // the same anatomy in the template frame
      ASSERT_LT(
          (atlas.ph.sulci[k].centre_line_template[0] - patient.ph.sulci[k].centre_line_template[0]).norm(),
          1e-9);
    const auto& al = atlas.seg.levels.back();
    const auto& pl = patient.seg.levels.back();
    const auto alignment =
        matching::align_surfaces(oriented(patient.surface.hierarchy.levels.back().mesh, pl.curvature),
                                 oriented(atlas.surface.hierarchy.levels.back().mesh, al.curvature));
    const auto m = matching::match_nodes(pl.nodes, al.nodes, alignment.transform);
    const auto pa = planted_of(atlas), pp = planted_of(patient);
    std::map<int, int> atlas_node_of, patient_node_of;  // planted id -> node id (when unique)
    for (std::size_t i = 0; i < pa.size(); ++i)
      atlas_node_of[pa[i]] = atlas_node_of.count(pa[i]) ? -1 : static_cast<int>(i) + 1;
    for (std::size_t i = 0; i < pp.size(); ++i)
      patient_node_of[pp[i]] = patient_node_of.count(pp[i]) ? -1 : static_cast<int>(i) + 1;
    int here = 0;
    double residual = 0;
    for (int s = 1; s <= a.sulci; ++s) {
      const auto ia = atlas_node_of.find(s), ip = patient_node_of.find(s);
      if (ia == atlas_node_of.end() || ip == patient_node_of.end() || ia->second < 0 || ip->second < 0)
        continue;
      for (const auto& x : m.matches) {
        if (x.patient == ip->second && x.atlas == ia->second) {
          ++here;
          residual += x.residual_mm;
        }
      }
    }
    std::printf(
        "seed %llu: %zu atlas / %zu patient nodes, %zu matches, %d of %d planted correct, mean residual "
        "%.2f mm, alignment start %d score %.3f\n",
        static_cast<unsigned long long>(seed), al.nodes.size(), pl.nodes.size(), m.matches.size(), here,
        a.sulci, here ? residual / here : 0.0, alignment.chosen, alignment.starts[alignment.chosen].score);
    planted += a.sulci;
    correct += here;
    // Coarse to fine: at every level, matched pairs should lie on the same planted sulcus.
    const auto levels = matching::match_hierarchy(patient.seg, atlas.seg, alignment.transform);
    for (std::size_t k = 0; k < levels.size(); ++k) {
      const auto near = [](const Subject& s, const segmentation::SulcusNode& n) {
        int best = 0;
        for (std::size_t q = 1; q < s.ph.sulci.size(); ++q)
          if ((n.centroid - s.ph.sulci[q].centroid).norm() < (n.centroid - s.ph.sulci[best].centroid).norm())
            best = static_cast<int>(q);
        return best;
      };
      int same = 0;
      for (const auto& x : levels[k].matches) {
        same += near(patient, patient.seg.levels[k].nodes[x.patient - 1]) ==
                        near(atlas, atlas.seg.levels[k].nodes[x.atlas - 1])
                    ? 1
                    : 0;
      }
      const auto sim = matching::graph_similarity(patient.seg.levels[k], atlas.seg.levels[k], levels[k]);
      std::printf(
          "  level %zu: %d/%d nodes, %zu matches, %d on the same planted sulcus, edges kept %d/%d, "
          "edit distance %.3f\n",
          k, sim.nodes_a, sim.nodes_b, levels[k].matches.size(), same, sim.edges_kept, sim.edges_a,
          sim.edit_distance);
      EXPECT_GE(same, 0.9 * static_cast<double>(levels[k].matches.size())) << "level " << k;
      EXPECT_GE(sim.fraction_matched, 0.85) << "level " << k;
    }
  }
  std::printf("planted sulci matched to their counterpart: %d of %d\n", correct, planted);
  EXPECT_GE(correct, 0.95 * planted);
}

// The deformation graph against the known map: atlas = the template frame (no deformation),
// so the true patient-to-atlas map is the inverse of the patient's phantom deformation.
TEST(Deformation, CarriesADeformedPhantomOntoItsTemplate) {
  const phantom::PhantomOptions a = brainmatch::testing::atlas_phantom_options(8);
  const phantom::PhantomOptions p = brainmatch::testing::deformed_patient_options(a);
  const Subject atlas = make_subject(a, "datlas");
  const Subject patient = make_subject(p, "dpatient");
  const int coarse = static_cast<int>(atlas.seg.levels.size()) - 1;
  const auto& al = atlas.seg.levels[coarse];
  const auto& pl = patient.seg.levels[coarse];
  const auto alignment =
      matching::align_surfaces(oriented(patient.surface.hierarchy.levels[coarse].mesh, pl.curvature),
                               oriented(atlas.surface.hierarchy.levels[coarse].mesh, al.curvature));
  const auto levels = matching::match_hierarchy(patient.seg, atlas.seg, alignment.transform);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> landmarks;
  for (const auto& m : levels[0].matches)
    landmarks.emplace_back(patient.seg.levels[0].nodes[m.patient - 1].centroid,
                           atlas.seg.levels[0].nodes[m.atlas - 1].centroid);
  const int mid = 2;  // dense terms on the 20 % level
  const auto moving =
      matching::classed_points(patient.surface.hierarchy.levels[mid].mesh, patient.seg.levels[mid].curvature);
  const auto fixed =
      matching::classed_points(atlas.surface.hierarchy.levels[mid].mesh, atlas.seg.levels[mid].curvature);
  // One way (patient samples to the atlas), the default (reverse pairs as well) and the
  // default with sulcus-consistent pairs (as `transfer` runs it).
  matching::DeformationOptions one_way;
  one_way.reverse_weight = 0;
  auto moving_grouped = moving, fixed_grouped = fixed;
  matching::assign_sulcus_groups(patient.seg.levels[mid].sulcus, atlas.seg.levels[mid].sulcus, levels[mid],
                                 &moving_grouped, &fixed_grouped);
  const matching::DeformationGraph graphs[3] = {
      matching::fit_deformation(moving, fixed, levels.back().transform, landmarks, one_way),
      matching::fit_deformation(moving, fixed, levels.back().transform, landmarks),
      matching::fit_deformation(moving_grouped, fixed_grouped, levels.back().transform, landmarks)};
  std::vector<double> before, after[3];
  const auto& verts = patient.ph.white_surface.vertices;
  for (std::size_t i = 0; i < verts.size(); i += 40) {
    const Eigen::Vector3d truth = phantom::invert_deformation(patient.ph.deformation, verts[i]);
    before.push_back((levels.back().transform.apply(verts[i]) - truth).norm());
    for (int g = 0; g < 3; ++g) after[g].push_back((graphs[g].apply(verts[i]) - truth).norm());
  }
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return std::make_pair(v[v.size() / 2], v[v.size() * 9 / 10]);
  };
  const auto [b50, b90] = median(before);
  std::printf("deformation: %zu nodes, %zu landmarks; similarity only: map error median/p90 %.2f/%.2f mm\n",
              graphs[0].nodes().size(), landmarks.size(), b50, b90);
  const char* names[3] = {"one way", "both ways (default)", "both ways, sulcus groups"};
  // Measured: 0.32/0.83, 0.28/0.66 and 0.27/0.65 mm (similarity 0.58/1.41); before the surface
  // offset was kept and the landmarks dropped: 0.40/0.75, 0.34/0.63 and 0.34/0.63 mm.
  for (int g = 0; g < 3; ++g) {
    const auto [a50, a90] = median(after[g]);
    std::printf("  %s: map error median/p90 %.2f/%.2f mm\n", names[g], a50, a90);
    EXPECT_LE(a50, b50) << names[g];
    EXPECT_LT(a90, 0.9 * b90) << names[g];
  }
  // Reverse pairs help on this pair.
  EXPECT_LT(median(after[1]).second, median(after[0]).second);
}

namespace {

// Appends a Fibonacci sphere of `count` points (outward normals) of one class to `p`, each
// with `group` when it is positive.
void add_sphere(const Eigen::Vector3d& centre, double radius, int count, matching::PointClass cls, int group,
                matching::ClassedPoints* p) {
  for (int i = 0; i < count; ++i) {
    const double z = 1.0 - (i + 0.5) * 2.0 / count, r = std::sqrt(1 - z * z), phi = 2.399963229728653 * i;
    const Eigen::Vector3d n(r * std::cos(phi), r * std::sin(phi), z);
    p->points.push_back(centre + radius * n);
    p->normals.push_back(n);
    p->cls.push_back(cls);
    if (group > 0) p->group.push_back(group);
  }
}

// Two concave spheres of radius 3 mm, centres (0,0,0) and (10,0,0), shifted by `dx`.
// `group` labels sphere 1 and 2 when asked.
matching::ClassedPoints two_spheres(double dx, bool groups) {
  matching::ClassedPoints p;
  for (int s = 0; s < 2; ++s)
    add_sphere({10.0 * s + dx, 0, 0}, 3.0, 400, matching::PointClass::kConcave, groups ? s + 1 : 0, &p);
  return p;
}

double mean_map_error(const matching::DeformationGraph& map, const matching::ClassedPoints& moving,
                      double dx) {
  double e = 0;
  for (const auto& x : moving.points) e += (map.apply(x) - (x - Eigen::Vector3d(dx, 0, 0))).norm();
  return e / static_cast<double>(moving.points.size());
}

// The mean distance of map(x) from R x over `points` (a known turn).
double mean_turn_error(const matching::DeformationGraph& map, const std::vector<Eigen::Vector3d>& points,
                       const Eigen::Matrix3d& R) {
  double e = 0;
  for (const auto& x : points) e += (map.apply(x) - R * x).norm();
  return e / static_cast<double>(points.size());
}

}  // namespace

TEST(Deformation, SulcusGroupsPairPointsWithTheirMatchedCounterparts) {
  // The moving spheres lie 6 mm right of their counterparts, so the first one's nearest
  // concave fixed points lie mostly on the wrong (second) sphere. With the groups each sphere
  // pairs only with its own counterpart and the map carries both back by 6 mm.
  matching::DeformationOptions o;
  o.node_spacing_mm = 4;
  const auto fixed_plain = two_spheres(0, false), moving_plain = two_spheres(6, false);
  const auto fixed = two_spheres(0, true), moving = two_spheres(6, true);
  const auto with = matching::fit_deformation(moving, fixed, {}, {}, o);
  const auto without = matching::fit_deformation(moving_plain, fixed_plain, {}, {}, o);
  const double e_with = mean_map_error(with, moving, 6), e_without = mean_map_error(without, moving, 6);
  std::printf("mean map error: %.2f mm with groups, %.2f mm without\n", e_with, e_without);
  EXPECT_LT(e_with, 0.5);
  EXPECT_GT(e_without, 1.5);  // a quarter of the shift left (4 nodes a point: above 2 mm; 6: 1.9 mm)
}

TEST(Deformation, SulcusGroupsComeFromTheMatchedSulci) {
  matching::ClassedPoints moving, fixed;
  moving.points.assign(5, Eigen::Vector3d::Zero());
  using matching::PointClass;
  const PointClass cc = PointClass::kConcave, cv = PointClass::kConvex;
  moving.cls = {cc, cc, cv, cc, cc};
  fixed.points.assign(4, Eigen::Vector3d::Zero());
  fixed.cls = {cc, cv, cc, cc};
  matching::GraphMatch match;
  match.matches = {{1, 7, 0, 0}, {3, 2, 0, 0}};  // patient sulcus 2 stays unmatched
  matching::assign_sulcus_groups({1, 2, 1, 3, 0}, {7, 7, 2, 0}, match, &moving, &fixed);
  EXPECT_EQ(moving.group, (std::vector<int>{7, -1, -1, 2, -1}));  // convex vertex 2: no group
  EXPECT_EQ(fixed.group, (std::vector<int>{7, -1, 2, -1}));
  EXPECT_THROW(matching::assign_sulcus_groups({1, 2}, {7, 7, 2, 0}, match, &moving, &fixed),
               InvalidInputError);
  // Groups (or classes, or normals) that are not one per point are refused.
  auto spheres = two_spheres(0, true);
  spheres.group.pop_back();
  EXPECT_THROW(matching::fit_deformation(spheres, two_spheres(6, true), {}, {}), InvalidInputError);
}

namespace {

// A convex Fibonacci sphere of `radius` around `centre`.
matching::ClassedPoints convex_sphere(const Eigen::Vector3d& centre, double radius, int count) {
  matching::ClassedPoints p;
  add_sphere(centre, radius, count, matching::PointClass::kConvex, 0, &p);
  return p;
}

}  // namespace

TEST(Deformation, KeepsTheSurfacesOffsetAlongTheNormals) {
  // The moving sphere (radius 30 mm) lies 0.4 mm outside the fixed one (radius 29.6): the
  // same anatomy whose surface another isovalue put 0.4 mm further out. The known answer
  // keeps the offset (the identity map, offset +0.4 mm); closing it instead shrinks the map
  // by 0.4 mm along every normal, and deep inside, where a volume atlas's labels are
  // carried, too.
  const auto fixed = convex_sphere({0, 0, 0}, 29.6, 4000);
  const auto same_centre = convex_sphere({0, 0, 0}, 30.0, 4000);
  matching::DeformationOptions keep, close;
  close.keep_surface_offset = false;
  const auto kept = matching::fit_deformation(same_centre, fixed, {}, {}, keep);
  const auto closed = matching::fit_deformation(same_centre, fixed, {}, {}, close);
  const double e_kept = mean_map_error(kept, same_centre, 0), e_closed = mean_map_error(closed, same_centre, 0);
  std::printf("same centre: mean map error %.3f mm keeping the offset (%.3f mm), %.3f mm closing it\n", e_kept,
              kept.surface_offset(), e_closed);
  EXPECT_LT(e_kept, 0.05);
  EXPECT_NEAR(kept.surface_offset(), 0.4, 0.02);
  EXPECT_GT(e_closed, 0.3);
  EXPECT_EQ(closed.surface_offset(), 0.0);
  EXPECT_LT((kept.apply({0, 0, 10}) - Eigen::Vector3d(0, 0, 10)).norm(), 0.02);
  EXPECT_GT((closed.apply({0, 0, 10}) - Eigen::Vector3d(0, 0, 10)).norm(), 0.1);
  // Moved 2 mm as well: the map still finds the shift (as well as without the offset:
  // 0.147 mm measured) and the offset.
  const auto shifted = convex_sphere({2, 0, 0}, 30.0, 4000);
  const auto moved = matching::fit_deformation(shifted, fixed, {}, {}, keep);
  const double e_moved = mean_map_error(moved, shifted, 2);
  std::printf("moved 2 mm: mean map error %.3f mm (offset %.3f mm)\n", e_moved, moved.surface_offset());
  EXPECT_LT(e_moved, 0.2);
  EXPECT_NEAR(moved.surface_offset(), 0.4, 0.05);
}

TEST(DeformationOptions, FacingPairSettingsAreChecked) {
  using brainmatch::matching::DeformationOptions;
  EXPECT_NO_THROW(DeformationOptions{}.validate());
  for (double c : {-1.5, 1.5, std::nan("")}) {
    DeformationOptions o;
    o.min_normal_cos = c;
    EXPECT_THROW(o.validate(), brainmatch::InvalidInputError) << c;
  }
  DeformationOptions off;
  off.min_normal_cos = -1;  // pairs regardless of normals
  EXPECT_NO_THROW(off.validate());
  DeformationOptions none;
  none.facing_candidates = 0;
  EXPECT_THROW(none.validate(), brainmatch::InvalidInputError);
}

// The atlas image of the turned-sphere tests: a smooth pattern (44-72 mm waves) and its world
// gradient.
double turn_pattern(const Eigen::Vector3d& x, Eigen::Vector3d* g) {
  const double a = x.x() / 7, b = x.y() / 9, c = x.z() / 8;
  if (g != nullptr)
    *g = Eigen::Vector3d(30 * std::cos(a) * std::cos(b) / 7, -30 * std::sin(a) * std::sin(b) / 9,
                         20 * std::cos(c) / 8);
  return 100 + 30 * std::sin(a) * std::cos(b) + 20 * std::sin(c);
}

// 20000 patient voxels in a shell of radii 34-46 mm whose intensities are the pattern at the
// points turned by R, on another scale (patient = bias(x) (atlas - offset) / 2); the atlas side
// is the pattern.
matching::IntensityPairs turned_pattern_pairs(const Eigen::Matrix3d& R, unsigned seed,
                                              const std::function<double(const Eigen::Vector3d&)>& bias,
                                              double offset = 10) {
  matching::IntensityPairs pairs;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), r(34, 46);
  while (pairs.points.size() < 20000) {
    const Eigen::Vector3d d(u(rng), u(rng), u(rng));
    if (d.norm() < 0.1 || d.norm() > 1) continue;
    const Eigen::Vector3d x = r(rng) * d.normalized();
    pairs.points.push_back(x);
    pairs.values.push_back(bias(x) * (turn_pattern(R * x, nullptr) - offset) / 2);
  }
  pairs.atlas = [](const Eigen::Vector3d& x, double* v, Eigen::Vector3d* g) {
    *v = turn_pattern(x, g);
    return true;
  };
  return pairs;
}

TEST(Deformation, IntensityRatioAbsorbsASlowBiasBetweenTheImages) {
  // As below (a 4 degree turn only the image inside a sphere can tell), but the patient's
  // intensities carry a slow bias the atlas's do not, a ramp of +-6 % across the sphere, as two
  // bias-field corrections leave: the linear intensity map alone reads it as misalignment.
  const double turn = 4.0 * std::acos(-1.0) / 180.0;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto bias = [](const Eigen::Vector3d& x) { return 1.0 + 0.06 * (x.x() + 0.5 * x.z()) / 46.0; };
  const auto sphere = convex_sphere({0, 0, 0}, 40.0, 6000);
  const auto pairs = turned_pattern_pairs(R, 7, bias);
  matching::DeformationOptions o;
  o.intensity_iterations = 4;
  o.intensity_offset = true;  // the planted scale has an offset
  o.ratio_spacing_mm = 0;
  const auto linear = matching::fit_deformation(sphere, sphere, {}, {}, o, &pairs);
  o.ratio_spacing_mm = 20;
  const auto with_ratio = matching::fit_deformation(sphere, sphere, {}, {}, o, &pairs);
  const double e_linear = mean_turn_error(linear, sphere.points, R);
  const double e_ratio = mean_turn_error(with_ratio, sphere.points, R);
  const auto& fit = with_ratio.intensity_fit();
  std::printf(
      "a 4 degree turn under a +-6 %% bias: mean map error %.3f mm with the linear intensity map, %.3f mm "
      "with "
      "the ratio field (its range %.3f-%.3f; the planted bias's inverse %.3f-%.3f)\n",
      e_linear, e_ratio, fit.ratio_low, fit.ratio_high, 1 / bias({46, 0, 23}), 1 / bias({-46, 0, -23}));
  // Measured: 0.924 mm with the linear map, 0.233 mm with the ratio (range 0.949-1.053; its
  // membrane energy keeps it flatter than the planted ramp, whose inverse spans 0.930-1.081 at
  // the sphere's extremes).
  EXPECT_LT(e_ratio, 0.35 * e_linear);
  EXPECT_LT(e_ratio, 0.3);
  EXPECT_LT(fit.ratio_low, 0.97);
  EXPECT_GT(fit.ratio_high, 1.03);
  EXPECT_GT(fit.ratio_low, 0.9);
  EXPECT_LT(fit.ratio_high, 1.1);
  EXPECT_EQ(linear.intensity_fit().ratio_low, 1.0);
  EXPECT_EQ(linear.intensity_fit().ratio_high, 1.0);
}

TEST(Deformation, IntensityPairsFindATurnTheSurfacesCannotSee) {
  // The patient is the atlas turned by 4 degrees about z through the centre of a sphere:
  // every surface pair is satisfied by the identity, so only the image inside can tell the
  // turn (the aperture problem of point-to-plane pairs along a surface). The atlas image is
  // a smooth pattern; the patient's intensities are it at the turned points, on another
  // scale (patient = (atlas - 10) / 2).
  const double turn = 4.0 * std::acos(-1.0) / 180.0;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto sphere = convex_sphere({0, 0, 0}, 40.0, 6000);
  const auto pairs = turned_pattern_pairs(R, 5, [](const Eigen::Vector3d&) { return 1.0; });
  matching::DeformationOptions o;
  o.intensity_iterations = 4;
  o.intensity_offset = true;  // the planted scale has an offset
  // The intensity ratio off first: this pattern is smooth (44-72 mm waves), so a smooth ratio
  // and the map can trade misalignment for intensity; with the default ratio the turn is still
  // found, less exactly (measured: 0.026 mm off, 0.158 mm with the default ratio).
  o.ratio_spacing_mm = 0;
  const auto surface_only = matching::fit_deformation(sphere, sphere, {}, {}, o);
  const auto with_image = matching::fit_deformation(sphere, sphere, {}, {}, o, &pairs);
  matching::DeformationOptions ratio_on = o;
  ratio_on.ratio_spacing_mm = matching::DeformationOptions{}.ratio_spacing_mm;
  const auto with_ratio = matching::fit_deformation(sphere, sphere, {}, {}, ratio_on, &pairs);
  const double e_surface = mean_turn_error(surface_only, sphere.points, R);
  const double e_image = mean_turn_error(with_image, sphere.points, R);
  const double e_ratio = mean_turn_error(with_ratio, sphere.points, R);
  std::printf("with the default intensity ratio: %.3f mm\n", e_ratio);
  EXPECT_LT(e_ratio, 0.25);
  const auto& fit = with_image.intensity_fit();
  std::printf(
      "a 4 degree turn (%.2f mm at the surface): mean map error %.3f mm with surface pairs only, %.3f mm "
      "with intensity pairs (%d pairs, gain %.3f, bias %.2f)\n",
      turn * 40, e_surface, e_image, fit.pairs, fit.gain, fit.bias);
  // The identity's error: 40 mm x 4 degrees x the mean sine of the colatitude (pi / 4), 2.19 mm.
  EXPECT_GT(e_surface, 2.0);
  EXPECT_LT(e_image, 0.05);
  EXPECT_EQ(fit.iterations, 4);
  EXPECT_GT(fit.pairs, 10000);
  EXPECT_NEAR(fit.gain, 2.0, 0.1);
  EXPECT_NEAR(fit.bias, 10.0, 3.0);
  EXPECT_EQ(surface_only.intensity_fit().iterations, 0);
  // The default intensity map, a gain alone (no signal on one side is none on the other),
  // finds the turn as well when the two scales differ by a factor (patient = atlas / 2); given
  // the offset scale above it cannot fit it, and misses the turn.
  const auto proportional = turned_pattern_pairs(
      R, 5, [](const Eigen::Vector3d&) { return 1.0; }, 0.0);
  matching::DeformationOptions gain_only = o;
  gain_only.intensity_offset = false;
  const auto with_gain = matching::fit_deformation(sphere, sphere, {}, {}, gain_only, &proportional);
  const auto offset_missed = matching::fit_deformation(sphere, sphere, {}, {}, gain_only, &pairs);
  const double e_gain = mean_turn_error(with_gain, sphere.points, R);
  const double e_missed = mean_turn_error(offset_missed, sphere.points, R);
  std::printf("gain alone: %.3f mm on the proportional scales (gain %.3f), %.3f mm on the offset ones\n",
              e_gain, with_gain.intensity_fit().gain, e_missed);
  EXPECT_LT(e_gain, 0.05);
  EXPECT_NEAR(with_gain.intensity_fit().gain, 2.0, 0.1);
  EXPECT_EQ(with_gain.intensity_fit().bias, 0.0);
  EXPECT_GT(e_missed, 0.2);
}
