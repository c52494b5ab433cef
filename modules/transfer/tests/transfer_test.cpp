// Label transfer against phantoms: the atlas is a phantom with its planted-sulcus label
// volume; the patient is the same anatomy deformed by up to 8 mm on another grid with noise.
// The transferred planted-sulcus labels are scored by Dice against the patient's truth.
#include "brainmatch/transfer/transfer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "brainmatch/core/error.h"
#include "brainmatch/curvature/curvature.h"
#include "brainmatch/matching/atlas_map.h"
#include "brainmatch/matching/deformation.h"
#include "brainmatch/matching/nearest.h"
#include "brainmatch/phantom/phantom.h"
#include "brainmatch/pipeline/surface_pipeline.h"
#include "brainmatch/segmentation/segmentation.h"
#include "brainmatch/testing/phantom_subject.h"
#include "brainmatch/testing/shapes.h"

using namespace brainmatch;
namespace fs = std::filesystem;

namespace {

using Subject = brainmatch::testing::PhantomSubject;

Subject make_subject(const phantom::PhantomOptions& po, const std::string& tag) {
  return brainmatch::testing::make_phantom_subject(po, "bm_transfer_" + tag);
}

// A subject's segmentation and level meshes, for map_onto_atlas.
matching::SegmentedLevels meshes(const Subject& s) {
  matching::SegmentedLevels levels{s.seg, {}};
  for (const auto& l : s.surface.hierarchy.levels) levels.meshes.emplace_back(l.mesh);
  return levels;
}

}  // namespace

TEST(Transfer, DiceIsOneForIdenticalMapsAndZeroForDisjoint) {
  volume::Volume a;
  a.geometry.size = {4, 4, 4};
  a.voxels.assign(64, 0.0f);
  volume::Volume b = a;
  for (int i = 0; i < 8; ++i) a.voxels[i] = b.voxels[i] = 1;
  for (int i = 8; i < 16; ++i) a.voxels[i] = 2;
  for (int i = 16; i < 20; ++i) b.voxels[i] = 2;
  const auto d = transfer::dice_per_label(a, b, 3);
  EXPECT_DOUBLE_EQ(d[1], 1.0);
  EXPECT_DOUBLE_EQ(d[2], 0.0);
  EXPECT_TRUE(std::isnan(d[3]));
}

TEST(Transfer, PlantedSulcusLabelsReachTheDeformedPhantom) {
  std::vector<double> all;
  for (const std::uint64_t seed : {3u, 40u}) {
    const phantom::PhantomOptions a = brainmatch::testing::atlas_phantom_options(seed);
    const phantom::PhantomOptions p = brainmatch::testing::deformed_patient_options(a);
    const Subject atlas = make_subject(a, "atlas" + std::to_string(seed));
    const Subject patient = make_subject(p, "patient" + std::to_string(seed));
    // The transfer job's recipe (align, match coarse to fine, deformation graph), defaults.
    const auto map = matching::map_onto_atlas(meshes(patient), meshes(atlas)).map;
    const auto& am = atlas.surface.hierarchy.levels[0].mesh;
    const auto atlas_labels =
        transfer::sample_vertex_labels(am, atlas.seg.levels[0].curvature.normals, atlas.ph.labels);
    const auto& pm = patient.surface.hierarchy.levels[0].mesh;
    const auto patient_labels = transfer::transfer_surface_labels(
        pm, matching::concave_flags(patient.seg.levels[0].curvature), map, am,
        matching::concave_flags(atlas.seg.levels[0].curvature), atlas_labels);
    // The truth on the patient surface, sampled the same way as the atlas's.
    const auto truth_labels =
        transfer::sample_vertex_labels(pm, patient.seg.levels[0].curvature.normals, patient.ph.labels);
    int agree = 0;
    for (std::size_t v = 0; v < pm.vertices.size(); ++v)
      agree += patient_labels[v] == truth_labels[v] ? 1 : 0;
    transfer::PaintOptions po;
    po.ribbon_low = 0.5 * patient.surface.isovalue.pial;  // inside the head: the atlas gate decides about CSF
    po.ribbon_high = patient.surface.isovalue.white;
    const auto carry = [&map](const Eigen::Vector3d& x) { return map.apply(x); };
    const auto painted =
        transfer::paint_ribbon(patient.ph.t1, pm, patient_labels, po, carry, &atlas.ph.labels);
    const auto dice = transfer::dice_per_label(painted, patient.ph.labels, a.sulci);
    std::vector<double> d;
    for (int l = 1; l <= a.sulci; ++l)
      if (!std::isnan(dice[l])) d.push_back(dice[l]);
    std::sort(d.begin(), d.end());
    double mean = 0;
    for (double x : d) mean += x;
    mean /= static_cast<double>(d.size());
    std::printf(
        "seed %llu: surface label agreement %.3f, volume Dice mean %.3f, min %.3f, median %.3f "
        "(map: %zu nodes)\n",
        static_cast<unsigned long long>(seed),
        static_cast<double>(agree) / static_cast<double>(pm.vertices.size()), mean, d.front(),
        d[d.size() / 2], map.nodes().size());
    all.insert(all.end(), d.begin(), d.end());
  }
  double mean = 0;
  for (double x : all) mean += x;
  mean /= static_cast<double>(all.size());
  // Measured 0.893 (seeds 3 and 40: 0.894 / 0.892); 0.90 and above with the plain 2-class
  // white isovalue, before the tissue floor moved it 1-3 % towards the white matter (the
  // ribbon painted between pial and white then reaches deeper than the planted labels).
  EXPECT_GE(mean, 0.885);
}

TEST(Transfer, SameBrainOnAnotherGridIsLabelledAsByTheTrueMap) {
  // Atlas and patient are one anatomy (deform_mm 0: the same world positions) seen through
  // another grid (anisotropic, oblique by 10 degrees) with 2 % noise: the true map is the
  // identity. The fitted map must stay near it, and its labels must be as good as the
  // identity's (the ceiling: what is left is the sampling and the painting).
  const phantom::PhantomOptions a = brainmatch::testing::atlas_phantom_options(5);
  phantom::PhantomOptions p = a;
  p.spacing = {1.3, 1.2, 1.4};
  p.oblique_deg = 10;
  p.noise = 0.02;
  const Subject atlas = make_subject(a, "same_atlas");
  const Subject patient = make_subject(p, "same_patient");
  const auto map = matching::map_onto_atlas(meshes(patient), meshes(atlas)).map;
  // The map's error at the true white surface and 10 mm inside it (the white matter).
  std::vector<double> error;
  const auto& ws = patient.ph.white_surface;
  for (std::size_t i = 0; i < ws.vertices.size(); i += 20) {
    error.push_back((map.apply(ws.vertices[i]) - ws.vertices[i]).norm());
    const Eigen::Vector3d deep = ws.vertices[i] + 10.0 * (Eigen::Vector3d::Zero() - ws.vertices[i]).normalized();
    error.push_back((map.apply(deep) - deep).norm());
  }
  std::sort(error.begin(), error.end());
  const double e50 = error[error.size() / 2], e90 = error[error.size() * 9 / 10];
  const auto& am = atlas.surface.hierarchy.levels[0].mesh;
  const auto atlas_labels = transfer::sample_vertex_labels(am, atlas.seg.levels[0].curvature.normals, atlas.ph.labels);
  const auto& pm = patient.surface.hierarchy.levels[0].mesh;
  const auto truth = transfer::sample_vertex_labels(pm, patient.seg.levels[0].curvature.normals, patient.ph.labels);
  const matching::DeformationGraph identity;
  const auto score = [&](const matching::DeformationGraph& m, double* agreement) {
    const auto labels = transfer::transfer_surface_labels(pm, matching::concave_flags(patient.seg.levels[0].curvature), m,
                                                          am, matching::concave_flags(atlas.seg.levels[0].curvature),
                                                          atlas_labels);
    int agree = 0, labelled = 0;
    for (std::size_t v = 0; v < pm.vertices.size(); ++v) {
      if (truth[v] == 0 && labels[v] == 0) continue;
      ++labelled;
      agree += labels[v] == truth[v] ? 1 : 0;
    }
    *agreement = static_cast<double>(agree) / std::max(1, labelled);
    transfer::PaintOptions po;
    po.ribbon_low = 0.5 * patient.surface.isovalue.pial;
    po.ribbon_high = patient.surface.isovalue.white;
    const auto carry = [&m](const Eigen::Vector3d& x) { return m.apply(x); };
    const auto painted = transfer::paint_ribbon(patient.ph.t1, pm, labels, po, carry, &atlas.ph.labels);
    const auto dice = transfer::dice_per_label(painted, patient.ph.labels, a.sulci);
    double mean = 0;
    int n = 0;
    for (int l = 1; l <= a.sulci; ++l)
      if (!std::isnan(dice[l])) {
        mean += dice[l];
        ++n;
      }
    return mean / std::max(1, n);
  };
  double agree_fit = 0, agree_true = 0;
  const double dice_fit = score(map, &agree_fit), dice_true = score(identity, &agree_true);
  std::printf("same brain: map error median %.2f mm, p90 %.2f mm (surface offset kept %.2f mm); labels: fitted map "
              "agreement %.3f, Dice %.3f; true map %.3f, %.3f\n",
              e50, e90, map.surface_offset(), agree_fit, dice_fit, agree_true, dice_true);
  // Measured: map error 0.21 / 0.48 mm; agreement 0.939 against 0.942 by the true map, Dice
  // 0.900 against 0.903.
  EXPECT_LT(e50, 0.35);
  EXPECT_LT(e90, 0.8);
  EXPECT_GE(agree_fit, agree_true - 0.01);
  EXPECT_GE(dice_fit, dice_true - 0.01);
}

// A 20 x 20 triangulated grid, left half label 1, right half label 2, with two isolated
// vertices (label 3 and label 2) inside the left half: one pass of the 1-ring vote removes
// the isolated labels and leaves every vertex two or more columns from the boundary alone.
TEST(Transfer, LabelSmoothingRemovesIsolatedLabelsAndKeepsRegions) {
  const int n = 20;
  const mesh::TriangleMesh m = brainmatch::shapes::grid_mesh(n);
  std::vector<int> labels(m.vertices.size());
  for (int v = 0; v < n * n; ++v) labels[v] = v % n < n / 2 ? 1 : 2;
  labels[5 * n + 4] = 3;
  labels[12 * n + 3] = 2;
  EXPECT_EQ(transfer::smooth_vertex_labels(m, labels, 0), labels);
  const std::vector<int> out = transfer::smooth_vertex_labels(m, labels, 1);
  EXPECT_EQ(out[5 * n + 4], 1);
  EXPECT_EQ(out[12 * n + 3], 1);
  for (int v = 0; v < n * n; ++v) {
    const int x = v % n;
    if (x <= n / 2 - 3) {
      EXPECT_EQ(out[v], 1) << v;
    }
    if (x >= n / 2 + 2) {
      EXPECT_EQ(out[v], 2) << v;
    }
  }
  EXPECT_THROW(transfer::smooth_vertex_labels(m, std::vector<int>(3, 1), 1), InvalidInputError);
}

TEST(Transfer, VolumeLabelsGoThroughTheMapOntoAnObliqueGrid) {
  // Atlas: 1 mm axis-aligned grid, a ball of radius 10 mm (label 5, a deep nucleus) inside a
  // ball of radius 20 mm (label 3). Patient: a 1.3 x 1.5 x 1.8 mm grid rotated by 25 degrees,
  // brain-bright inside 30 mm, already painted 3 inside 20 mm (what the ribbon pass left).
  // The map moves patient points by +4 mm in x, so the patient's ball sits at x = -4 mm.
  const Eigen::Vector3d o(0, 0, 0), shift(4, 0, 0);
  const auto atlas_grid = shapes::oblique_geometry({60, 60, 60}, {1, 1, 1}, Eigen::Matrix3d::Identity(), o);
  const auto atlas = shapes::sample(atlas_grid, [&](const Eigen::Vector3d& p) {
    const double r = (p - o).norm();
    return r < 10 ? 5.0 : (r < 20 ? 3.0 : 0.0);
  });
  const auto grid = shapes::oblique_geometry({50, 44, 36}, {1.3, 1.5, 1.8},
                                             shapes::rotation(25, Eigen::Vector3d(1, 2, 3).normalized()), o);
  const auto t1 =
      shapes::sample(grid, [&](const Eigen::Vector3d& p) { return (p - o).norm() < 30 ? 1.0 : 0.0; });
  volume::Volume dseg =
      shapes::sample(grid, [&](const Eigen::Vector3d& p) { return (p - o).norm() < 20 ? 3.0 : 0.0; });
  transfer::PaintOptions po;
  po.ribbon_low = 0.5;
  po.ribbon_high = 2.0;
  po.threads = 2;
  const auto map = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(x + shift); };
  transfer::paint_volume_labels(t1, po, map, atlas, {5}, &dseg);
  int inside = 0, inside_five = 0, outside = 0, outside_kept = 0;
  for (int k = 0; k < grid.size[2]; ++k)
    for (int j = 0; j < grid.size[1]; ++j)
      for (int i = 0; i < grid.size[0]; ++i) {
        const Eigen::Vector3d p = grid.to_world(Eigen::Vector3d(i, j, k));
        const double r = (p + shift - o).norm();  // radius of the image in the atlas
        const float l = dseg.at(i, j, k);
        if (r < 9.0) {
          ++inside;
          inside_five += l == 5.0f ? 1 : 0;
        } else if (r > 11.0) {  // label 3 is not a volume label: the ribbon's labels (or 0) stay
          ++outside;
          outside_kept += l == ((p - o).norm() < 20 ? 3.0f : 0.0f) ? 1 : 0;
        }
      }
  EXPECT_GT(inside, 500);
  EXPECT_EQ(inside_five, inside);  // every voxel whose image lies in the atlas ball
  EXPECT_EQ(outside_kept, outside);
  // Nothing changes without volume labels.
  volume::Volume again = dseg;
  transfer::paint_volume_labels(t1, po, map, atlas, {}, &again);
  EXPECT_EQ(again.voxels, dseg.voxels);
}

// The scene of the region tests: an atlas grid of 1 mm voxels around the origin, a bright
// brain ball of 8 mm on an oblique anisotropic patient grid, and a region of 10 mm.
struct RegionScene {
  const Eigen::Vector3d o{0, 0, 0};
  const volume::VolumeGeometry atlas_grid =
      shapes::oblique_geometry({40, 40, 40}, {1, 1, 1}, Eigen::Matrix3d::Identity(), o);
  const volume::VolumeGeometry grid = shapes::oblique_geometry(
      {30, 28, 26}, {1.1, 1.2, 1.3}, shapes::rotation(15, Eigen::Vector3d(0, 1, 1).normalized()), o);
  const volume::Volume t1 =
      shapes::sample(grid, [this](const Eigen::Vector3d& p) { return (p - o).norm() < 8 ? 1.0 : 0.0; });
  std::vector<std::uint8_t> region = [this] {
    std::vector<std::uint8_t> r(t1.voxels.size());
    for (int k = 0; k < grid.size[2]; ++k)
      for (int j = 0; j < grid.size[1]; ++j)
        for (int i = 0; i < grid.size[0]; ++i)
          r[t1.index(i, j, k)] = (grid.to_world(Eigen::Vector3d(i, j, k)) - o).norm() < 10;
    return r;
  }();
  //! The label 7 on the atlas voxels from `inner` to 12 mm from the origin.
  volume::Volume atlas_label(double inner) const {
    return shapes::sample(atlas_grid, [this, inner](const Eigen::Vector3d& p) {
      const double r = (p - o).norm();
      return r >= inner && r < 12 ? 7.0 : 0.0;
    });
  }
  //! The painting's intensity bounds for the scene's brain (1 inside, 0 outside).
  static transfer::PaintOptions paint_options() {
    transfer::PaintOptions po;
    po.ribbon_low = 0.5;
    po.ribbon_high = 2.0;
    return po;
  }
  static Eigen::Vector3d identity(const Eigen::Vector3d& x) { return x; }
};

// With a region the labels through the map reach the region's voxels whatever their
// intensity, and no others: a brain of radius 8 mm (bright), an atlas label ball of 12 mm
// (as AAL labels the CSF around the brain), a region of 10 mm. Without the region only the
// brain's voxels are labelled.
TEST(Transfer, VolumeLabelsReachTheRegionWhateverItsIntensity) {
  const RegionScene scene;
  const Eigen::Vector3d& o = scene.o;
  const volume::VolumeGeometry& grid = scene.grid;
  const volume::Volume& t1 = scene.t1;
  const std::vector<std::uint8_t>& region = scene.region;
  const auto atlas = scene.atlas_label(0);
  const transfer::PaintOptions po = RegionScene::paint_options();
  const auto identity = RegionScene::identity;
  volume::Volume brain_only = t1, reach = t1;
  std::fill(brain_only.voxels.begin(), brain_only.voxels.end(), 0.0f);
  std::fill(reach.voxels.begin(), reach.voxels.end(), 0.0f);
  transfer::paint_volume_labels(t1, po, identity, atlas, {7}, &brain_only);
  transfer::paint_volume_labels(t1, po, {{identity, &atlas}}, {7}, &reach, nullptr, &region);
  long long wrong_brain = 0, wrong_reach = 0, labelled_beyond_brain = 0;
  for (int k = 0; k < grid.size[2]; ++k)
    for (int j = 0; j < grid.size[1]; ++j)
      for (int i = 0; i < grid.size[0]; ++i) {
        const std::size_t q = t1.index(i, j, k);
        const double r = (grid.to_world(Eigen::Vector3d(i, j, k)) - o).norm();
        if (r > 7.5 && r < 8.5) continue;   // the brain's edge voxels: either way
        if (r > 9.5 && r < 10.5) continue;  // the region's (the nearest atlas voxel decides at 12)
        wrong_brain += brain_only.voxels[q] != (r < 8 ? 7.0f : 0.0f);
        wrong_reach += reach.voxels[q] != (r < 10 ? 7.0f : 0.0f);
        labelled_beyond_brain += reach.voxels[q] != 0.0f && r > 8.5;
      }
  EXPECT_EQ(wrong_brain, 0);
  EXPECT_EQ(wrong_reach, 0);
  EXPECT_GT(labelled_beyond_brain, 500);
  std::vector<std::uint8_t> short_region(10, 1);
  EXPECT_THROW(
      transfer::paint_volume_labels(t1, po, {{identity, &atlas}}, {7}, &reach, nullptr, &short_region),
      InvalidInputError);
}

// A volume atlas decides where its labels are. The atlas labels a shell, 5 to 12 mm from the
// centre (its hole stands for AAL's unlabelled white matter); the ribbon painting wrote 3
// over the whole region (10 mm). With the atlas's extent, the shell takes the atlas label,
// the hole keeps 3 only within volume_fill_mm of the shell and is 0 (confidence 0) deeper;
// without it, the hole keeps 3 everywhere. Two atlases, one of which labels the hole: half
// of them label it, and the painting stays.
TEST(Transfer, AVolumeAtlasLeavesUnlabelledWhatItDoesNotLabel) {
  const RegionScene scene;
  const Eigen::Vector3d& o = scene.o;
  const volume::VolumeGeometry& grid = scene.grid;
  const volume::Volume& t1 = scene.t1;
  const std::vector<std::uint8_t>& region = scene.region;
  const auto shell = scene.atlas_label(5), ball = scene.atlas_label(0);
  transfer::PaintOptions po;
  po.ribbon_low = 0.5;
  po.ribbon_high = 2.0;
  po.volume_fill_mm = 2.0;
  const auto identity = [](const Eigen::Vector3d& x) { return x; };
  volume::Volume painted = t1;
  for (std::size_t q = 0; q < painted.voxels.size(); ++q) painted.voxels[q] = region[q] ? 3.0f : 0.0f;
  const auto run = [&](const std::vector<transfer::AtlasView>& atlases, bool extent, double fill,
                       volume::Volume* confidence) {
    volume::Volume dseg = painted;
    transfer::PaintOptions p = po;
    p.volume_fill_mm = fill;
    *confidence = painted;  // the painting's confidence: 1 wherever it painted
    for (float& c : confidence->voxels) c = c != 0.0f ? 1.0f : 0.0f;
    transfer::paint_volume_labels(t1, p, atlases, {7}, &dseg, confidence, &region, extent);
    return dseg;
  };
  volume::Volume c_extent, c_exact, c_all, c_two;
  const auto extent = run({{identity, &shell}}, true, 2.0, &c_extent);
  const auto exact = run({{identity, &shell}}, true, 0.0, &c_exact);
  const auto all = run({{identity, &shell}}, false, 2.0, &c_all);
  const auto two = run({{identity, &shell}, {identity, &ball}}, true, 0.0, &c_two);
  long long wrong_extent = 0, wrong_exact = 0, wrong_all = 0, wrong_two = 0, cleared = 0, kept = 0;
  for (int k = 0; k < grid.size[2]; ++k)
    for (int j = 0; j < grid.size[1]; ++j)
      for (int i = 0; i < grid.size[0]; ++i) {
        const std::size_t q = t1.index(i, j, k);
        const double r = (grid.to_world(Eigen::Vector3d(i, j, k)) - o).norm();
        if (r > 9.5) continue;  // the region's edge and beyond: tested above
        // The nearest atlas voxel decides within half a voxel diagonal of the shell's inner
        // edge (5 mm), the ball of labelled voxel centres within 2 mm of it.
        if ((r > 4.0 && r < 6.0) || (r > 2.5 && r < 3.5)) continue;
        const float in_shell = r >= 5 ? 7.0f : 0.0f;
        wrong_extent += extent.voxels[q] != (r >= 5 ? 7.0f : r > 3 ? 3.0f : 0.0f);
        wrong_exact += exact.voxels[q] != (r >= 5 ? 7.0f : 0.0f);
        wrong_all += all.voxels[q] != (r >= 5 ? 7.0f : 3.0f);
        wrong_two += two.voxels[q] != 7.0f;  // the ball's label: half of the atlases carry it
        wrong_exact += c_exact.voxels[q] != (in_shell != 0.0f ? 1.0f : 0.0f);
        cleared += extent.voxels[q] == 0.0f && r < 2.5;
        kept += extent.voxels[q] == 3.0f;
      }
  EXPECT_EQ(wrong_extent, 0);
  EXPECT_EQ(wrong_exact, 0);
  EXPECT_EQ(wrong_all, 0);
  EXPECT_EQ(wrong_two, 0);
  EXPECT_GT(cleared, 20);
  EXPECT_GT(kept, 20);
  volume::Volume dseg = painted;
  transfer::PaintOptions bad = po;
  bad.volume_fill_mm = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(
      transfer::paint_volume_labels(t1, bad, {{identity, &shell}}, {7}, &dseg, nullptr, &region, true),
      InvalidInputError);
}

// The same shell over an unlabelled hole, with tissue classes: the patient is grey matter
// everywhere, the atlas grey on the side x > o.x and white on the other. Within
// volume_fill_mm of the shell the hole keeps the painting's 3 only where the two tissues
// differ (the map is taken to be off there); where both are grey the atlas's choice not to
// label stands (0). An atlas without tissue, or a patient without, fills as before.
TEST(Transfer, AVolumeAtlasFillsOnlyWhereTheTissuesDiffer) {
  const RegionScene scene;
  const auto shell = scene.atlas_label(5);
  transfer::PaintOptions po = RegionScene::paint_options();
  po.volume_fill_mm = 2.0;
  const auto identity = RegionScene::identity;
  const auto atlas_tissue = [&scene](const Eigen::Vector3d& y) {
    return y.x() > scene.o.x() ? transfer::kGrey : transfer::kWhite;
  };
  const std::vector<transfer::TissueClass> grey(scene.t1.voxels.size(), transfer::kGrey);
  const std::vector<transfer::TissueClass> unknown(scene.t1.voxels.size(), transfer::kUnknown);
  volume::Volume painted = scene.t1;
  for (std::size_t q = 0; q < painted.voxels.size(); ++q) painted.voxels[q] = scene.region[q] ? 3.0f : 0.0f;
  const auto run = [&](const transfer::AtlasView& atlas, const std::vector<transfer::TissueClass>* patient) {
    volume::Volume dseg = painted;
    transfer::paint_volume_labels(scene.t1, po, {atlas}, {7}, &dseg, nullptr, &scene.region, true, patient);
    return dseg;
  };
  const auto tissues = run({identity, &shell, atlas_tissue}, &grey);
  const auto no_atlas_tissue = run({identity, &shell}, &grey);
  const auto no_patient_tissue = run({identity, &shell, atlas_tissue}, &unknown);
  long long wrong = 0, wrong_before = 0, kept = 0, cleared = 0;
  for (int k = 0; k < scene.grid.size[2]; ++k)
    for (int j = 0; j < scene.grid.size[1]; ++j)
      for (int i = 0; i < scene.grid.size[0]; ++i) {
        const std::size_t q = scene.t1.index(i, j, k);
        const Eigen::Vector3d x = scene.grid.to_world(Eigen::Vector3d(i, j, k));
        const double r = (x - scene.o).norm();
        if (r > 9.5 || (r > 4.0 && r < 6.0) || (r > 2.5 && r < 3.5) || std::abs(x.x() - scene.o.x()) < 0.5)
          continue;
        const float before = r >= 5 ? 7.0f : r > 3 ? 3.0f : 0.0f;
        const float expected = r >= 5 ? 7.0f : (r > 3 && x.x() < scene.o.x()) ? 3.0f : 0.0f;
        wrong += tissues.voxels[q] != expected;
        wrong_before += (no_atlas_tissue.voxels[q] != before) + (no_patient_tissue.voxels[q] != before);
        kept += r < 5 && tissues.voxels[q] == 3.0f;
        cleared += r > 3 && r < 5 && tissues.voxels[q] == 0.0f;
      }
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(wrong_before, 0);
  EXPECT_GT(kept, 10);
  EXPECT_GT(cleared, 10);
  EXPECT_EQ(transfer::tissue_class(0.4, 0.5, 2.0), transfer::kCsf);
  EXPECT_EQ(transfer::tissue_class(0.5, 0.5, 2.0), transfer::kGrey);
  EXPECT_EQ(transfer::tissue_class(2.0, 0.5, 2.0), transfer::kWhite);
}

// Two spheres stand for the two hemispheres, labelled 1 (left) and 2 (right) in the atlas. A
// map that carries the patient's left sphere onto the atlas's right one transfers the wrong
// hemisphere's labels, unless the vote keeps each hemisphere's voters (VertexSides).
TEST(Transfer, TheHemisphereVoteKeepsEachHemispheresLabels) {
  mesh::TriangleMesh two;
  std::vector<int> side, labels;
  for (const double cx : {-25.0, 25.0}) {
    const mesh::TriangleMesh s = shapes::icosphere(3, 20);
    const int base = two.vertex_count();
    for (const auto& v : s.vertices) {
      two.vertices.push_back(v + Eigen::Vector3d(cx, 0, 0));
      side.push_back(cx < 0 ? 0 : 1);
      labels.push_back(cx < 0 ? 1 : 2);
    }
    for (const auto& f : s.faces) two.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
  }
  matching::Similarity shift;
  shift.translation = Eigen::Vector3d(50, 0, 0);
  const matching::DeformationGraph map(shift, {}, 4);
  const std::vector<int> concave(two.vertices.size(), 0);
  const auto plain = transfer::surface_label_votes(two, concave, map, two, concave, labels);
  const transfer::VertexSides sides{side, side};
  const auto kept = transfer::surface_label_votes(two, concave, map, two, concave, labels, {}, &sides);
  for (std::size_t v = 0; v < two.vertices.size(); ++v) {
    if (side[v] == 0) {
      EXPECT_EQ(plain.best[v], 2) << v;  // carried onto the other hemisphere
    }
    EXPECT_EQ(kept.best[v], labels[v]) << v;
  }
  const std::vector<int> short_side(3, 0);
  const transfer::VertexSides bad{short_side, side};
  EXPECT_THROW(transfer::surface_label_votes(two, concave, map, two, concave, labels, {}, &bad), InvalidInputError);
}

// The vote's shortcut on a flat grid of 1 mm spacing, labelled 1 for x < 0 and 2 for x > 0
// (columns at x = +-0.5, +-1.5, ...): known answers. The gap of a vertex at x is |x| + 0.5
// (the nearest vertex across x = 0 on its row); with 5 neighbours the reach is 1 (itself and
// its four grid neighbours) inside, 2 at a corner.
TEST(Transfer, TheVoteShortcutKnowsEachVertexsGapAndReach) {
  mesh::TriangleMesh grid;
  std::vector<int> labels;
  const int n = 20;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = i - n / 2 + 0.5;
      grid.vertices.emplace_back(x, j, 0);
      labels.push_back(x < 0 ? 1 : 2);
    }
  const auto s = transfer::vote_shortcut(grid, labels, {}, 5, 2);
  ASSERT_EQ(s.reach.size(), grid.vertices.size());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const std::size_t v = static_cast<std::size_t>(i * n + j);
      const double x = grid.vertices[v].x();
      EXPECT_NEAR(s.gap[v], std::abs(x) + 0.5, 1e-6) << i << " " << j;
      EXPECT_GE(static_cast<double>(s.gap[v]), 0.0);
      if (i > 0 && j > 0 && i < n - 1 && j < n - 1) {
        EXPECT_NEAR(s.reach[v], 1.0, 1e-6) << i << " " << j;
      }
      if ((i == 0 || i == n - 1) && (j == 0 || j == n - 1)) {  // itself, 1, 1, sqrt 2, then 2
        EXPECT_NEAR(s.reach[v], 2.0, 1e-6);
      }
    }
  // One side of the grid (x > 0) and the cut: a vertex's reach is the larger of the two sets'.
  std::vector<int> sides(grid.vertices.size());
  for (std::size_t v = 0; v < sides.size(); ++v) sides[v] = grid.vertices[v].x() < 0 ? 0 : 1;
  const auto by_side = transfer::vote_shortcut(grid, labels, sides, 5, 1);
  EXPECT_EQ(by_side.gap, s.gap);
  for (std::size_t v = 0; v < sides.size(); ++v) EXPECT_GE(by_side.reach[v], s.reach[v]);
  // On the side's edge (x = -0.5), the set of its own side has no neighbour across x = 0.
  EXPECT_NEAR(by_side.reach[static_cast<std::size_t>((n / 2 - 1) * n + n / 2)], std::sqrt(2.0), 1e-6);
  EXPECT_THROW(transfer::vote_shortcut(grid, {1, 2}, {}, 5), InvalidInputError);
  EXPECT_THROW(transfer::vote_shortcut(grid, labels, {}, 0), InvalidInputError);
  std::vector<int> bad_sides(sides);
  bad_sides[3] = 2;
  EXPECT_THROW(transfer::vote_shortcut(grid, labels, bad_sides, 5), InvalidInputError);
}

// The spread voters of a sphere's vertices: no two closer than the spacing, every other vertex
// closer than it to one of them, the first vertex kept, the same subset twice; all of them
// at spacing 0.
TEST(Transfer, SpreadVotersAreSpacedAndCoverTheOthers) {
  const mesh::TriangleMesh sphere = shapes::icosphere(4, 30);  // 2562 vertices, edges ~1.6 mm
  const double spacing = 2.5;
  const auto kept = transfer::spread_voters(sphere.vertices, spacing);
  ASSERT_FALSE(kept.empty());
  EXPECT_EQ(kept.front(), 0);
  EXPECT_TRUE(std::is_sorted(kept.begin(), kept.end()));
  EXPECT_EQ(transfer::spread_voters(sphere.vertices, spacing), kept);
  std::vector<char> in(sphere.vertices.size(), 0);
  for (int j : kept) in[j] = 1;
  for (std::size_t a = 0; a < kept.size(); ++a)
    for (std::size_t b = a + 1; b < kept.size(); ++b)
      ASSERT_GE((sphere.vertices[kept[a]] - sphere.vertices[kept[b]]).norm(), spacing)
          << kept[a] << " " << kept[b];
  for (std::size_t v = 0; v < sphere.vertices.size(); ++v) {
    if (in[v]) continue;
    double nearest = 1e9;
    for (int j : kept) nearest = std::min(nearest, (sphere.vertices[j] - sphere.vertices[v]).norm());
    EXPECT_LT(nearest, spacing) << v;
  }
  // A real thinning: fewer than half of the vertices, more than a tenth.
  EXPECT_LT(kept.size(), sphere.vertices.size() / 2);
  EXPECT_GT(kept.size(), sphere.vertices.size() / 10);
  EXPECT_EQ(transfer::spread_voters(sphere.vertices, 0).size(), sphere.vertices.size());
  // Exactly the greedy rule's subset, also for points spread over kilometres (the grid's cells
  // then grow past the spacing).
  const auto greedy = [](const std::vector<Eigen::Vector3d>& p, double d) {
    std::vector<int> out;
    for (std::size_t i = 0; i < p.size(); ++i) {
      bool near = false;
      for (int j : out) near = near || (p[j] - p[i]).squaredNorm() < d * d;
      if (!near) out.push_back(static_cast<int>(i));
    }
    return out;
  };
  EXPECT_EQ(kept, greedy(sphere.vertices, spacing));
  std::vector<Eigen::Vector3d> wide = sphere.vertices;
  for (int c = 0; c < 200; ++c) wide.emplace_back(1e6 * std::sin(c), 1e6 * std::cos(3.0 * c), 0.5 * c);
  for (int c = 0; c < 50; ++c)
    wide.push_back(wide[static_cast<std::size_t>(c) * 7] + Eigen::Vector3d(0.3, 0, 0));
  EXPECT_EQ(transfer::spread_voters(wide, spacing), greedy(wide, spacing));
}

// With a voter spacing only the spread voters vote: the atlas vertices left out carry a label
// of their own (99), which no patient vertex receives; with all vertices voting, it appears.
TEST(Transfer, OnlyTheSpreadVotersVote) {
  const mesh::TriangleMesh atlas = shapes::icosphere(5, 40);
  const mesh::TriangleMesh patient = shapes::icosphere(4, 40);
  const double spacing = 2.0;
  const auto kept = transfer::spread_voters(atlas.vertices, spacing);
  std::vector<int> labels(atlas.vertices.size(), 99), concave(atlas.vertices.size(), 0),
      patient_concave(patient.vertices.size(), 0);
  for (int j : kept) labels[j] = 1 + (atlas.vertices[j].x() > 0);
  const matching::DeformationGraph identity;
  transfer::SurfaceTransferOptions o;
  o.neighbours = 16;
  o.voter_spacing_mm = spacing;
  const auto spread =
      transfer::surface_label_votes(patient, patient_concave, identity, atlas, concave, labels, o);
  EXPECT_EQ(std::count(spread.labels.begin(), spread.labels.end(), 99), 0);
  EXPECT_EQ(std::count(spread.labels.begin(), spread.labels.end(), 1) +
                std::count(spread.labels.begin(), spread.labels.end(), 2),
            static_cast<long>(spread.labels.size()));
  o.voter_spacing_mm = 0;
  const auto all =
      transfer::surface_label_votes(patient, patient_concave, identity, atlas, concave, labels, o);
  EXPECT_GT(std::count(all.best.begin(), all.best.end(), 99), 0);
}

// The vote with the shortcut equals the vote without it, exactly, on a labelled sphere (eight
// octant labels) seen through a rotation and scaling, with and without hemispheres, for the
// vote's two widths; and it certifies most vertices of regions this large.
TEST(Transfer, TheVoteShortcutGivesTheSameVotes) {
  const mesh::TriangleMesh atlas = shapes::icosphere(5, 40);
  std::vector<int> labels(atlas.vertices.size()), concave(atlas.vertices.size()),
      sides(atlas.vertices.size());
  for (std::size_t v = 0; v < atlas.vertices.size(); ++v) {
    const Eigen::Vector3d& p = atlas.vertices[v];
    labels[v] = 1 + (p.x() > 0) + 2 * (p.y() > 0) + 4 * (p.z() > 0);
    concave[v] = std::sin(p.x() / 3) > 0.2;
    sides[v] = std::abs(p.x()) < 0.3 ? -1 : p.x() > 0;
  }
  const mesh::TriangleMesh patient = shapes::icosphere(4, 38);
  std::vector<int> patient_concave(patient.vertices.size()), patient_sides(patient.vertices.size());
  for (std::size_t v = 0; v < patient.vertices.size(); ++v) {
    patient_concave[v] = std::cos(patient.vertices[v].y() / 4) > 0;
    patient_sides[v] = std::abs(patient.vertices[v].x()) < 0.5 ? -1 : patient.vertices[v].x() > 0;
  }
  matching::Similarity turn;
  turn.rotation = shapes::rotation(7, {1, 2, 0});
  turn.scale = 40.0 / 38.0;
  const matching::DeformationGraph map(turn, {}, 4);
  const transfer::VertexSides vs{patient_sides, sides};
  // The vote's two widths over all atlas vertices, and 32 of the voters spread 1.6 mm apart
  // (37 % of the vertices, which lie 1.4 mm apart): fewer certified, as the nearest voter lies
  // farther (2 d grows).
  for (const auto& [k, spacing] : std::vector<std::pair<int, double>>{{6, 0.0}, {64, 0.0}, {32, 1.6}}) {
    transfer::SurfaceTransferOptions o;
    o.neighbours = k;
    o.voter_spacing_mm = spacing;
    o.threads = 2;
    const auto voters = transfer::spread_voters(atlas.vertices, spacing);
    std::vector<Eigen::Vector3d> voter_points;
    for (int j : voters) voter_points.push_back(atlas.vertices[j]);
    for (const transfer::VertexSides* with : {static_cast<const transfer::VertexSides*>(nullptr), &vs}) {
      const auto shortcut = transfer::vote_shortcut(atlas, labels, with ? sides : std::vector<int>{},
                                                    spacing > 0 ? k : 64, 2, spacing);
      const auto plain =
          transfer::surface_label_votes(patient, patient_concave, map, atlas, concave, labels, o, with);
      const auto fast = transfer::surface_label_votes(patient, patient_concave, map, atlas, concave, labels,
                                                      o, with, &shortcut);
      EXPECT_EQ(fast.best, plain.best) << k;
      EXPECT_EQ(fast.offsets, plain.offsets) << k;
      EXPECT_EQ(fast.labels, plain.labels) << k;
      EXPECT_EQ(fast.shares, plain.shares) << k;
      // The voters and their trees given as at an atlas's load: the same votes; trees built
      // for other sides are not used.
      if (spacing > 0) {
        transfer::VoteShortcut loaded = shortcut;
        loaded.voters = voters;
        loaded.trees = transfer::voter_trees(atlas, voters, with ? sides : std::vector<int>{});
        const auto given = transfer::surface_label_votes(patient, patient_concave, map, atlas, concave,
                                                         labels, o, with, &loaded);
        EXPECT_EQ(given.offsets, plain.offsets) << k;
        EXPECT_EQ(given.labels, plain.labels) << k;
        EXPECT_EQ(given.shares, plain.shares) << k;
        if (with) {
          loaded.trees = transfer::voter_trees(atlas, voters, std::vector<int>(sides.size(), 0));
          EXPECT_EQ(transfer::surface_label_votes(patient, patient_concave, map, atlas, concave, labels, o,
                                                  with, &loaded)
                        .shares,
                    plain.shares)
              << k;
          EXPECT_THROW(transfer::voter_trees(atlas, voters, std::vector<int>(3, 0)), InvalidInputError);
        }
      }
      // Certified vertices: those whose nearest voter's 2 d + reach is below its gap.
      const matching::NearestPoints tree(voter_points);
      int certified = 0;
      for (const auto& p : patient.vertices) {
        const auto [i, d2] = tree.nearest(map.apply(p));
        const int j = voters[i];
        certified += 2 * std::sqrt(d2) + shortcut.reach[j] < shortcut.gap[j];
      }
      std::printf("k %d, voters %zu of %zu, %s: %d of %d patient vertices certified\n", k, voters.size(),
                  atlas.vertices.size(), with ? "by side" : "whole", certified, patient.vertex_count());
      EXPECT_GT(certified, patient.vertex_count() / (spacing > 0 ? 3 : 2));
    }
  }
  // A shortcut for fewer neighbours than the vote's is not used: the same votes.
  const auto narrow = transfer::vote_shortcut(atlas, labels, {}, 6, 1);
  transfer::SurfaceTransferOptions wide;
  wide.neighbours = 64;
  EXPECT_EQ(
      transfer::surface_label_votes(patient, patient_concave, map, atlas, concave, labels, wide, nullptr,
                                    &narrow)
          .shares,
      transfer::surface_label_votes(patient, patient_concave, map, atlas, concave, labels, wide).shares);
  // Nor is one of other voters than the vote's. A shortcut that certifies every vertex (reach
  // 0, gap infinite) changes the votes where it is used, and changes nothing with the voters
  // of another spacing (spread voters against all vertices, and back).
  transfer::VoteShortcut lying;
  lying.neighbours = 64;
  lying.reach.assign(atlas.vertices.size(), 0.0f);
  lying.gap.assign(atlas.vertices.size(), std::numeric_limits<float>::infinity());
  transfer::SurfaceTransferOptions spread;
  spread.neighbours = 32;
  spread.voter_spacing_mm = 2.0;
  for (const double lying_spacing : {0.0, 2.0}) {
    lying.voter_spacing_mm = lying_spacing;
    for (const auto* vote : {&wide, &spread}) {
      const auto with = transfer::surface_label_votes(patient, patient_concave, map, atlas, concave, labels,
                                                      *vote, nullptr, &lying);
      const auto plain =
          transfer::surface_label_votes(patient, patient_concave, map, atlas, concave, labels, *vote);
      if (lying_spacing == vote->voter_spacing_mm) {
        EXPECT_NE(with.shares, plain.shares) << lying_spacing;
      } else {
        EXPECT_EQ(with.shares, plain.shares) << lying_spacing;
      }
    }
  }
}

TEST(Transfer, RibbonVoxelsFoundBeforeTheLabelsPaintTheSameBytes) {
  // A ball of "white matter" (intensity 3) in a shell of "cortex" (2) in background (0) on an
  // oblique grid, its white surface an icosphere at the boundary. The ribbon (at least
  // ribbon_low, within ribbon_mm of a vertex; above ribbon_high only within half a voxel of
  // one) is known by brute force; painting from it gives paint_ribbon's bytes.
  const Eigen::Vector3d centre(3, -2, 5);
  const auto g = brainmatch::shapes::oblique_geometry(
      {40, 36, 38}, {1.1, 1.0, 1.2}, brainmatch::shapes::rotation(20, Eigen::Vector3d(1, 2, 3).normalized()),
      centre);
  const volume::Volume t1 = brainmatch::shapes::sample(g, [&](const Eigen::Vector3d& x) {
    const double r = (x - centre).norm();
    return r < 10 ? 3.0 : (r < 14 ? 2.0 : 0.0);
  });
  mesh::TriangleMesh surface = brainmatch::shapes::icosphere(3, 10.0);
  for (auto& v : surface.vertices) v += centre;
  transfer::PaintOptions po;
  po.ribbon_low = 1.0;
  po.ribbon_high = 2.5;
  po.ribbon_mm = 3.0;
  po.threads = 1;
  const transfer::RibbonVoxels one = transfer::find_ribbon_voxels(t1, surface, po);
  po.threads = 3;
  const transfer::RibbonVoxels three = transfer::find_ribbon_voxels(t1, surface, po);
  EXPECT_EQ(one.voxel, three.voxel);
  EXPECT_EQ(one.vertex, three.vertex);
  ASSERT_EQ(one.voxel.size(), one.vertex.size());
  EXPECT_TRUE(std::is_sorted(one.voxel.begin(), one.voxel.end()));
  // Brute force: every voxel, its nearest vertex.
  const Eigen::Vector3d sp = g.spacing();
  const double pv = 0.5 * (sp[0] + sp[1] + sp[2]) / 3.0;
  std::vector<std::size_t> expected;
  std::size_t checked = 0;
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i) {
        const std::size_t q = t1.index(i, j, k);
        if (!(t1.voxels[q] >= po.ribbon_low)) continue;
        const Eigen::Vector3d x = g.to_world(Eigen::Vector3d(i, j, k));
        double best = std::numeric_limits<double>::infinity();
        for (const auto& v : surface.vertices) best = std::min(best, (v - x).squaredNorm());
        const double reach = t1.voxels[q] >= po.ribbon_high ? std::min(po.ribbon_mm, pv) : po.ribbon_mm;
        if (best <= reach * reach) expected.push_back(q);
      }
  EXPECT_EQ(one.voxel, expected);
  for (std::size_t r = 0; r < one.voxel.size(); r += 7, ++checked) {
    const std::size_t q = one.voxel[r];
    const Eigen::Vector3d x = g.to_world(Eigen::Vector3d(static_cast<double>(q % g.size[0]),
                                                         static_cast<double>((q / g.size[0]) % g.size[1]),
                                                         static_cast<double>(q / (g.size[0] * g.size[1]))));
    double best = std::numeric_limits<double>::infinity();
    for (const auto& v : surface.vertices) best = std::min(best, (v - x).squaredNorm());
    EXPECT_DOUBLE_EQ((surface.vertices[static_cast<std::size_t>(one.vertex[r])] - x).squaredNorm(), best);
  }
  EXPECT_GT(checked, 100u);
  // Labels by the vertex's side (x of the centre), a gate that keeps y > centre only.
  std::vector<int> labels(surface.vertices.size());
  std::vector<float> confidence(surface.vertices.size());
  for (std::size_t v = 0; v < labels.size(); ++v) {
    labels[v] = surface.vertices[v].x() < centre.x() ? 1 : (surface.vertices[v].z() < centre.z() ? 0 : 2);
    confidence[v] = static_cast<float>(v % 10) / 10.0f;
  }
  volume::Volume gate_labels =
      brainmatch::shapes::sample(g, [&](const Eigen::Vector3d& x) { return x.y() > centre.y() ? 1.0 : 0.0; });
  const std::vector<transfer::AtlasView> gate = {{[](const Eigen::Vector3d& x) { return x; }, &gate_labels}};
  for (const auto& views : {std::vector<transfer::AtlasView>{}, gate}) {
    po.threads = 1;
    volume::Volume c1, c2;
    const auto direct = transfer::paint_ribbon(t1, surface, labels, po, views, &confidence, &c1);
    po.threads = 2;
    const auto found = transfer::paint_ribbon(one, labels, po, views, &confidence, &c2);
    EXPECT_EQ(direct.voxels, found.voxels);
    EXPECT_EQ(c1.voxels, c2.voxels);
    EXPECT_EQ(found.geometry.voxel_to_ras, g.voxel_to_ras);
    EXPECT_GT(std::count(found.voxels.begin(), found.voxels.end(), 2.0f), 100);
  }
  // A ribbon found with other options, or for another surface, is refused.
  transfer::PaintOptions wider = po;
  wider.ribbon_mm = 4.0;
  EXPECT_THROW(transfer::paint_ribbon(one, labels, wider, {}), InvalidInputError);
  labels.pop_back();
  EXPECT_THROW(transfer::paint_ribbon(one, labels, po, {}), InvalidInputError);
}

// The transfer finds one atlas's alignment beside the patient's segmentation, from the
// coarsest level's curvature computed on its own: the normals are the segmentation's, and
// map_onto_atlas given that alignment finds the same map as when it aligns itself. A
// different alignment given is the one used (it is not found again).
TEST(Transfer, AlignmentFoundBesideTheSegmentationGivesTheSameMap) {
  const phantom::PhantomOptions a = brainmatch::testing::atlas_phantom_options(3);
  const phantom::PhantomOptions p = brainmatch::testing::deformed_patient_options(a);
  const Subject atlas = make_subject(a, "beside_atlas");
  const Subject patient = make_subject(p, "beside_patient");
  const auto& coarse = patient.surface.hierarchy.levels.back().mesh;
  const auto normals = curvature::compute_curvature(coarse).normals;
  ASSERT_EQ(normals, patient.seg.levels.back().curvature.normals);
  const matching::AtlasMapOptions options;
  const matching::AlignmentResult aligned = matching::align_surfaces(
      {coarse.vertices, normals},
      {atlas.surface.hierarchy.levels.back().mesh.vertices, atlas.seg.levels.back().curvature.normals},
      options.alignment);
  const auto alone = matching::map_onto_atlas(meshes(patient), meshes(atlas), options);
  const auto given = matching::map_onto_atlas(meshes(patient), meshes(atlas), options, {}, nullptr, &aligned);
  EXPECT_EQ(alone.alignment.transform.matrix(), given.alignment.transform.matrix());
  EXPECT_EQ(alone.agreement, given.agreement);
  ASSERT_EQ(alone.levels.size(), given.levels.size());
  for (std::size_t k = 0; k < alone.levels.size(); ++k)
    EXPECT_EQ(alone.levels[k].matches.size(), given.levels[k].matches.size()) << "level " << k;
  ASSERT_EQ(alone.map.nodes().size(), given.map.nodes().size());
  const auto& pm = patient.surface.hierarchy.levels[0].mesh;
  for (std::size_t v = 0; v < pm.vertices.size(); v += 97)
    ASSERT_EQ(alone.map.apply(pm.vertices[v]), given.map.apply(pm.vertices[v])) << "vertex " << v;
  matching::AlignmentResult moved = aligned;
  moved.transform.translation += Eigen::Vector3d(3, 0, 0);
  const auto other = matching::map_onto_atlas(meshes(patient), meshes(atlas), options, {}, nullptr, &moved);
  EXPECT_EQ(other.alignment.transform.matrix(), moved.transform.matrix());
  EXPECT_NE(other.alignment.transform.matrix(), alone.alignment.transform.matrix());
}
