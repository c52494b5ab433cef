#include "brainmatch/phantom/phantom.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "brainmatch/core/error.h"
#include "brainmatch/testing/scratch.h"
#include "brainmatch/volume/io.h"
#include "brainmatch/volume/isovalue.h"
#include "brainmatch/volume/smooth.h"

using namespace brainmatch;
using phantom::Phantom;
using phantom::PhantomOptions;
using phantom::PlantedSulcus;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

PhantomOptions small_options() {
  PhantomOptions o;
  o.seed = 7;
  o.sulci = 12;
  o.voxel_mm = 2.0;
  return o;
}

const Phantom& plain() {
  static const Phantom p = phantom::make_phantom(small_options());
  return p;
}

PhantomOptions deformed_options() {
  PhantomOptions o = small_options();
  o.deform_mm = 6.0;
  return o;
}

const Phantom& deformed() {
  static const Phantom p = phantom::make_phantom(deformed_options());
  return p;
}

fs::path temp_dir(const std::string& name) {
  fs::path d = brainmatch::testing::scratch_path("phantom-" + name);
  fs::remove_all(d);
  return d;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

double point_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double t = d.squaredNorm() > 0 ? std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
  return (a + t * d - p).norm();
}

// Least distance from the points of one set of polylines to the segments of another.
double polyline_distance(const std::vector<std::vector<Eigen::Vector3d>>& x,
                         const std::vector<std::vector<Eigen::Vector3d>>& y) {
  double best = 1e300;
  for (const auto& line : x)
    for (const auto& p : line)
      for (const auto& other : y)
        for (std::size_t i = 1; i < other.size(); ++i)
          best = std::min(best, point_segment(p, other[i - 1], other[i]));
  return best;
}

// Rim-to-rim gap recomputed from the returned polylines (world frame when `world`).
double rim_gap_brute(const PlantedSulcus& a, const PlantedSulcus& b, bool world) {
  const std::vector<std::vector<Eigen::Vector3d>> la =
      world ? std::vector<std::vector<Eigen::Vector3d>>{a.centre_line, a.branch}
            : std::vector<std::vector<Eigen::Vector3d>>{a.centre_line_template, a.branch_template};
  const std::vector<std::vector<Eigen::Vector3d>> lb =
      world ? std::vector<std::vector<Eigen::Vector3d>>{b.centre_line, b.branch}
            : std::vector<std::vector<Eigen::Vector3d>>{b.centre_line_template, b.branch_template};
  return std::min(polyline_distance(la, lb), polyline_distance(lb, la)) - 0.5 * (a.width_mm + b.width_mm);
}

bool are_neighbours(const PlantedSulcus& a, int b) {
  return std::find(a.neighbours.begin(), a.neighbours.end(), b) != a.neighbours.end();
}

// World positions of the voxels of each label.
std::map<int, std::vector<Eigen::Vector3d>> label_points(const volume::Volume& labels) {
  std::map<int, std::vector<Eigen::Vector3d>> out;
  const auto& g = labels.geometry;
  for (int k = 0; k < g.size[2]; ++k)
    for (int j = 0; j < g.size[1]; ++j)
      for (int i = 0; i < g.size[0]; ++i) {
        const int l = static_cast<int>(std::lround(labels.at(i, j, k)));
        if (l != 0) out[l].push_back(g.to_world(Eigen::Vector3d(i, j, k)));
      }
  return out;
}

Eigen::Vector3d mean(const std::vector<Eigen::Vector3d>& v) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  for (const auto& p : v) s += p;
  return s / static_cast<double>(v.size());
}

Eigen::Vector3d json_v3(const nlohmann::json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

}  // namespace

TEST(Phantom, SameSeedSameBytes) {
  PhantomOptions o = small_options();
  o.noise = 0.05;
  o.bias = 0.1;
  o.deform_mm = 4;
  const fs::path a = temp_dir("a"), b = temp_dir("b");
  phantom::write_phantom(a, phantom::make_phantom(o), o);
  phantom::write_phantom(b, phantom::make_phantom(o), o);
  for (const char* name :
       {"t1.nii.gz", "labels.nii.gz", "white.surf.gii", "sulci.json", "deformation.json"}) {
    const std::string x = read_bytes(a / name), y = read_bytes(b / name);
    EXPECT_FALSE(x.empty()) << name;
    EXPECT_TRUE(x == y) << name << " differs between two runs with the same seed";
  }
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(Phantom, DifferentSeedDifferentSulci) {
  PhantomOptions o = small_options();
  o.seed = 8;
  const Phantom other = phantom::make_phantom(o);
  const Phantom& base = plain();
  ASSERT_EQ(other.sulci.size(), base.sulci.size());
  // No centre line of one phantom starts where any centre line of the other does.
  for (const auto& s : base.sulci) {
    for (const auto& t : other.sulci) EXPECT_GT((s.centre_line.front() - t.centre_line.front()).norm(), 0.5);
  }
  EXPECT_NE(base.labels.voxels, other.labels.voxels);
}

TEST(Phantom, PlantsExactlyKSulciWithLabels) {
  for (int k : {6, 12, 30}) {
    PhantomOptions o = small_options();
    o.sulci = k;
    o.seed = 3;
    const Phantom p = k == 12 ? plain() : phantom::make_phantom(o);
    ASSERT_EQ(static_cast<int>(p.sulci.size()), k);
    const auto points = label_points(p.labels);
    EXPECT_EQ(static_cast<int>(points.size()), k) << "distinct nonzero labels for K = " << k;
    for (int id = 1; id <= k; ++id) {
      const auto& s = p.sulci[id - 1];
      EXPECT_EQ(s.id, id);
      ASSERT_TRUE(points.count(id)) << "label " << id << " has no voxels";
      EXPECT_EQ(static_cast<long long>(points.at(id).size()), s.label_voxels);
    }
    // round(K / 4) sulci branch.
    int branches = 0;
    for (const auto& s : p.sulci) branches += !s.branch.empty();
    EXPECT_EQ(branches, std::max(1, static_cast<int>(std::lround(k / 4.0))));
  }
}

TEST(Phantom, CentreLinesLieOnTheBodySurfaceAndBranchesLeaveAtThirtyToSixtyDegrees) {
  const Phantom& p = plain();
  for (const auto& s : p.sulci) {
    for (const auto& c : s.centre_line_template)
      EXPECT_LT(std::abs(phantom::body_signed_distance(p.body, c)), 1e-6);
    EXPECT_GE(s.length_mm, 19.5);
    EXPECT_LE(s.length_mm, 45.5);
    EXPECT_GE(s.depth_mm, 3.0);
    EXPECT_LE(s.depth_mm, 15.0);
    EXPECT_GE(s.width_mm, 2 * small_options().voxel_mm - 1e-9);
    EXPECT_LE(s.width_mm, 9.0 + 1e-9);
    if (s.branch.empty()) continue;
    const auto& c = s.centre_line_template;
    const int j = s.branch_junction;
    ASSERT_GT(j, 0);
    EXPECT_TRUE(s.branch_template.front().isApprox(c[j]));
    const Eigen::Vector3d main_dir = (c[j + 1] - c[j - 1]).normalized();
    const Eigen::Vector3d branch_dir = (s.branch_template[4] - s.branch_template[0]).normalized();
    const double angle = std::acos(std::clamp(main_dir.dot(branch_dir), -1.0, 1.0)) * 180 / kPi;
    EXPECT_GE(angle, 28.0) << "sulcus " << s.id;
    EXPECT_LE(angle, 62.0) << "sulcus " << s.id;
  }
}

TEST(Phantom, NeighboursAreSymmetricAndGapsSeparated) {
  // Gaps recomputed from the returned centre lines: in the template frame (where they were
  // planted) and in the world frame of the image (through the deformation, when there is one).
  PhantomOptions o = small_options();
  o.sulci = 30;
  o.deform_mm = 8;
  const Phantom crowded = phantom::make_phantom(o);
  for (const Phantom* p : {&plain(), &deformed(), &crowded}) {
    const auto points = label_points(p->labels);
    int with = 0;
    std::vector<double> near, far;
    for (const auto& a : p->sulci) {
      EXPECT_LE(a.neighbours.size(), 3u);
      with += !a.neighbours.empty();
      ASSERT_EQ(a.neighbours.size(), a.neighbour_gap_mm.size());
      for (const auto& b : p->sulci) {
        if (b.id <= a.id) continue;
        EXPECT_EQ(are_neighbours(a, b.id), are_neighbours(b, a.id)) << a.id << " " << b.id;
        const double planted = rim_gap_brute(a, b, false);
        const double world = rim_gap_brute(a, b, true);
        EXPECT_NEAR(planted, phantom::rim_gap(a, b), 0.01);
        // The carved (labelled) voxels of two grooves never touch.
        double voxel_gap = 1e300;
        for (const auto& x : points.at(a.id))
          for (const auto& y : points.at(b.id)) voxel_gap = std::min(voxel_gap, (x - y).norm());
        if (are_neighbours(a, b.id)) {
          near.push_back(world);
          EXPECT_GE(planted, 4.0 - 0.01) << a.id << " " << b.id;
          EXPECT_LE(planted, 7.0 + 0.01) << a.id << " " << b.id;
          EXPECT_LT(world, 8.0) << a.id << " " << b.id;
          EXPECT_GT(voxel_gap, 3.0) << a.id << " " << b.id;
        } else {
          far.push_back(world);
          EXPECT_GE(planted, 18.0 - 0.01) << a.id << " " << b.id;
          EXPECT_GT(world, 15.0) << a.id << " " << b.id;
          EXPECT_GT(voxel_gap, 10.0) << a.id << " " << b.id;
        }
      }
    }
    const int k = static_cast<int>(p->sulci.size());
    EXPECT_GE(3 * with, k) << "at least a third of the sulci have a neighbour";
    EXPECT_LE(2 * with, k + 2) << "about half at most";
    ASSERT_FALSE(near.empty());
    std::printf(
        "K=%d world rim gaps: neighbours %.2f..%.2f mm (%zu pairs), others from %.2f mm (%zu pairs)\n", k,
        *std::min_element(near.begin(), near.end()), *std::max_element(near.begin(), near.end()), near.size(),
        *std::min_element(far.begin(), far.end()), far.size());
  }
}

TEST(Phantom, CentroidsLieOnTheSurfaceNearTheGroove) {
  for (const Phantom* p : {&plain(), &deformed()}) {
    for (const auto& s : p->sulci) {
      ASSERT_GT(s.area_mm2, 0) << s.id;
      const Eigen::Vector3d t = phantom::invert_deformation(p->deformation, s.centroid);
      // Inside the groove, below the body surface, next to the white surface.
      EXPECT_LT(phantom::blade_distance(s, t), 0.5 * s.width_mm + 1.0) << s.id;
      EXPECT_LT(phantom::body_signed_distance(p->body, t), 0.0) << s.id;
      for (const auto& o : p->sulci) {
        if (o.id != s.id) {
          EXPECT_GT(phantom::blade_distance(o, t), 0.5 * o.width_mm + 1.0);
        }
      }
      double nearest = 1e300;
      for (const auto& v : p->white_surface.vertices) nearest = std::min(nearest, (v - s.centroid).norm());
      EXPECT_LT(nearest, 0.5 * s.width_mm + 1.0) << s.id;
      // Patch areas against the groove integrated along the centre line. Per unit length the
      // basin has two walls of the blade depth, a half-cylinder floor and two 1 mm bands; the
      // concave part the floor and the walls below 1 mm under the body surface.
      double basin = 0, concave = 0;
      auto add = [&](const std::vector<Eigen::Vector3d>& c, const std::vector<double>& depth) {
        for (std::size_t i = 1; i < c.size(); ++i) {
          const double blade = std::max(0.0, 0.5 * (depth[i] + depth[i - 1]) - 0.5 * s.width_mm);
          const double len = (c[i] - c[i - 1]).norm();
          basin += len * (2 * blade + kPi * 0.5 * s.width_mm + 2.0);
          concave += len * (2 * std::max(0.0, blade - 1.0) + kPi * 0.5 * s.width_mm);
        }
      };
      add(s.centre_line_template, s.centre_line_depth_mm);
      add(s.branch_template, s.branch_depth_mm);
      EXPECT_NEAR(s.basin_area_mm2 / basin, 1.0, 0.2)
          << s.id << " basin area " << s.basin_area_mm2 << " expected " << basin;
      EXPECT_NEAR(s.area_mm2 / concave, 1.0, 0.25)
          << s.id << " concave area " << s.area_mm2 << " expected " << concave;
      EXPECT_LT(s.area_mm2, s.basin_area_mm2);
      // The concave part lies deeper than the basin: its centroid is farther below the surface.
      EXPECT_LT(phantom::body_signed_distance(p->body, t),
                phantom::body_signed_distance(p->body,
                                              phantom::invert_deformation(p->deformation, s.basin_centroid)))
          << s.id;
    }
  }
}

TEST(Phantom, ObliqueAnisotropicGridKeepsWorldGeometry) {
  PhantomOptions a = small_options();
  a.voxel_mm = 1.5;
  a.deform_mm = 4;
  PhantomOptions b = a;
  b.spacing = Eigen::Vector3d(1.2, 1.5, 1.8);
  b.oblique_deg = 30;
  b.mirrored = true;
  const Phantom pa = phantom::make_phantom(a), pb = phantom::make_phantom(b);
  EXPECT_TRUE(pb.labels.geometry.flips_handedness());
  EXPECT_FALSE(pa.labels.geometry.flips_handedness());
  EXPECT_TRUE(pb.labels.geometry.spacing().isApprox(b.spacing, 1e-9));
  const auto la = label_points(pa.labels), lb = label_points(pb.labels);
  ASSERT_EQ(la.size(), lb.size());
  const double vol_a = 1.5 * 1.5 * 1.5, vol_b = 1.2 * 1.5 * 1.8;
  for (std::size_t i = 0; i < pa.sulci.size(); ++i) {
    const auto& sa = pa.sulci[i];
    const auto& sb = pb.sulci[i];
    ASSERT_EQ(sa.centre_line.size(), sb.centre_line.size());
    EXPECT_LT((sa.centre_line.front() - sb.centre_line.front()).norm(), 1e-9);
    EXPECT_LT((mean(la.at(sa.id)) - mean(lb.at(sa.id))).norm(), 1.5) << sa.id;
    EXPECT_LT((sa.centroid - sb.centroid).norm(), 1.5) << sa.id;
    EXPECT_NEAR(static_cast<double>(sb.label_voxels) * vol_b / (static_cast<double>(sa.label_voxels) * vol_a),
                1.0, 0.2)
        << sa.id;
    EXPECT_NEAR(sb.area_mm2 / sa.area_mm2, 1.0, 0.1) << sa.id;
  }
}

TEST(Phantom, AutomaticIsovalueFallsBetweenGreyAndWhite) {
  for (double noise : {0.0, 0.05}) {
    PhantomOptions o = small_options();
    o.voxel_mm = 1.5;
    o.noise = noise;
    o.bias = noise > 0 ? 0.1 : 0.0;
    const Phantom p = phantom::make_phantom(o);
    const auto choice = volume::choose_isovalue(p.t1, volume::smooth(p.t1));
    const double g = p.grey_intensity, w = p.white_intensity;
    EXPECT_GT(choice.white, g);
    EXPECT_LT(choice.white, w);
    // In the middle half, so that a two-voxel groove (its smoothed centre ~ g + 0.68 (w - g))
    // still cuts the automatic isosurface.
    EXPECT_GT(choice.white, g + 0.25 * (w - g)) << "noise " << noise;
    EXPECT_LT(choice.white, w - 0.25 * (w - g)) << "noise " << noise;
    std::printf("noise %.2f: automatic white isovalue %.2f (grey %.0f, white %.0f)\n", noise, choice.white, g,
                w);
  }
}

TEST(Phantom, NoiseAndBiasFollowTheOptions) {
  PhantomOptions o = small_options();
  o.noise = 0.05;
  o.bias = 0.1;
  const Phantom p = phantom::make_phantom(o);
  const Phantom& clean = plain();
  // Same anatomy; the residual in deep white matter is the bias times white plus noise.
  EXPECT_EQ(p.labels.voxels, clean.labels.voxels);
  double sum = 0, sum2 = 0;
  long long n = 0, background_nonzero = 0;
  for (std::size_t q = 0; q < p.t1.voxels.size(); ++q) {
    if (clean.t1.voxels[q] == 0) {
      background_nonzero += p.t1.voxels[q] != 0;
      continue;
    }
    if (clean.t1.voxels[q] != static_cast<float>(o.white_intensity)) continue;
    const int k = static_cast<int>(q / (p.t1.geometry.size[0] * p.t1.geometry.size[1]));
    const int j = static_cast<int>(q / p.t1.geometry.size[0] % p.t1.geometry.size[1]);
    const int i = static_cast<int>(q % p.t1.geometry.size[0]);
    const double b = phantom::bias_field(p.bias, p.t1.geometry.to_world(Eigen::Vector3d(i, j, k)));
    EXPECT_LE(std::abs(b - 1.0), o.bias + 1e-12);
    const double r = p.t1.voxels[q] - b * o.white_intensity;
    sum += r;
    sum2 += r * r;
    ++n;
  }
  ASSERT_GT(n, 10000);
  const double m = sum / static_cast<double>(n);
  const double sd = std::sqrt(sum2 / static_cast<double>(n) - m * m);
  EXPECT_NEAR(m, 0.0, 0.05);
  EXPECT_NEAR(sd / (o.noise * o.white_intensity), 1.0, 0.02);
  EXPECT_EQ(background_nonzero, 0);
}

TEST(Phantom, LabelledVoxelsAreDarkerThanTheWhiteSurfaceIsovalue) {
  const Phantom& p = plain();
  const double mid = 0.5 * (p.white_intensity + p.grey_intensity);
  for (std::size_t q = 0; q < p.labels.voxels.size(); ++q) {
    if (p.labels.voxels[q] != 0) {
      ASSERT_LT(p.t1.voxels[q], mid);
    }
  }
  // The noise-free white surface is one closed piece.
  const auto t = mesh::analyze_topology(p.white_surface);
  EXPECT_TRUE(t.is_closed_manifold());
  EXPECT_EQ(t.components, 1);
}

TEST(Phantom, TwoHemispheresAreSeparatedByTheFissureAndJoinedBelow) {
  PhantomOptions o = small_options();
  o.hemispheres = true;
  const Phantom p = phantom::make_phantom(o);
  const double half_gap = o.grey_mm + std::max(o.csf_mm, o.voxel_mm);
  // One closed white surface (the bridge joins the hemispheres) that stays out of the fissure:
  // where it is open, no vertex lies nearer the plane than the white half-gap (less a voxel).
  const auto t = mesh::analyze_topology(p.white_surface);
  EXPECT_TRUE(t.is_closed_manifold());
  EXPECT_EQ(t.components, 1);
  int left = 0, right = 0, in_fissure = 0;
  for (const auto& v : p.white_surface.vertices) {
    (v.x() < 0 ? left : right) += 1;
    if (phantom::fissure_distance(p.body, v) < 1e-9 + std::abs(v.x()) && std::abs(v.x()) < half_gap - o.voxel_mm)
      ++in_fissure;
  }
  EXPECT_EQ(in_fissure, 0);
  EXPECT_GT(std::min(left, right), p.white_surface.vertex_count() / 3);
  // Every planted sulcus keeps clear of the plane, and there are as many as asked for.
  EXPECT_EQ(static_cast<int>(p.sulci.size()), o.sulci);
  for (const auto& s : p.sulci)
    for (const auto& c : s.centre_line_template) EXPECT_GT(std::abs(c.x()), 0.5 * s.width_mm + half_gap) << s.id;
  // On the plane, inside the body above the bridge, the image is CSF-dark, not tissue.
  const Eigen::Vector3d top(0, 0, 0.5 * o.semi_axes_mm.z());
  const Eigen::Vector3d ijk = p.t1.geometry.to_voxel(top);
  const float value = p.t1.at(static_cast<int>(std::lround(ijk.x())), static_cast<int>(std::lround(ijk.y())),
                              static_cast<int>(std::lround(ijk.z())));
  EXPECT_LT(value, 0.5 * (o.grey_intensity + o.csf_intensity));
  // Without the option, the same seed's body is whole there.
  const Phantom whole = phantom::make_phantom(small_options());
  EXPECT_GT(whole.t1.at(static_cast<int>(std::lround(ijk.x())), static_cast<int>(std::lround(ijk.y())),
                        static_cast<int>(std::lround(ijk.z()))),
            0.5 * (o.white_intensity + o.grey_intensity));
}

TEST(Phantom, DeformationIsSmoothAndBounded) {
  const Phantom& p = deformed();
  const auto& d = p.deformation;
  const double limit = deformed_options().deform_mm;
  double worst = 0, worst_nonlinear = 0, worst_jump = 0;
  const double h = 0.5;
  for (double z = -70; z <= 70; z += 4.1)
    for (double y = -95; y <= 95; y += 4.1)
      for (double x = -80; x <= 80; x += 4.1) {
        const Eigen::Vector3d q(x, y, z);
        if (phantom::body_signed_distance(p.body, q) > 4.0) continue;  // the head
        const Eigen::Vector3d f = phantom::apply_deformation(d, q);
        worst = std::max(worst, (f - q).norm());
        worst_nonlinear =
            std::max(worst_nonlinear,
                     (f - (d.rotation * (q - d.rotation_centre) + d.rotation_centre + d.translation)).norm());
        // Smooth: over 0.5 mm the map moves like a near-rigid motion.
        for (int axis = 0; axis < 3; ++axis) {
          const Eigen::Vector3d e = h * Eigen::Vector3d::Unit(axis);
          const Eigen::Vector3d step = phantom::apply_deformation(d, q + e) - f;
          worst_jump = std::max(worst_jump, (step - d.rotation * e).norm() / h);
        }
        EXPECT_LT((phantom::invert_deformation(d, f) - q).norm(), 1e-5);
      }
  // deform_mm bounds the whole displacement; the nonlinear part reaches half of it.
  EXPECT_LE(worst, limit);
  EXPECT_LE(worst_nonlinear, 0.5 * limit + 0.01);
  EXPECT_GE(worst_nonlinear, 0.45 * limit);
  EXPECT_LT(worst_jump, 0.25);
  EXPECT_NEAR(d.nonlinear_max_mm, 0.5 * limit, 1e-9);
  EXPECT_LE(d.rigid_max_mm, 0.5 * limit);

  // The forward map in deformation.json, evaluated as documented, reproduces the centre lines.
  const fs::path dir = temp_dir("deform");
  phantom::write_phantom(dir, p, deformed_options());
  std::ifstream in(dir / "deformation.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  Eigen::Matrix3d r;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) r(a, b) = j["rotation"][a][b].get<double>();
  const Eigen::Vector3d c = json_v3(j["rotation_centre"]), t = json_v3(j["translation"]);
  const double sigma = j["sigma_mm"].get<double>();
  auto phi = [&](const Eigen::Vector3d& q) {
    Eigen::Vector3d x = r * (q - c) + c + t;
    for (const auto& k : j["rbf"]) {
      x += json_v3(k["weight"]) * std::exp(-(q - json_v3(k["centre"])).squaredNorm() / (2 * sigma * sigma));
    }
    return x;
  };
  EXPECT_NEAR((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  for (const auto& s : p.sulci) {
    for (std::size_t i = 0; i < s.centre_line.size(); ++i) {
      EXPECT_LT((phi(s.centre_line_template[i]) - s.centre_line[i]).norm(), 1e-9);
    }
    EXPECT_LT((s.centre_line_template.front() - s.centre_line.front()).norm(), limit + 1e-9);
  }
  // Without deformation the world frame is the template frame.
  for (const auto& s : plain().sulci) EXPECT_EQ(s.centre_line.front(), s.centre_line_template.front());
  fs::remove_all(dir);
}

TEST(Phantom, WritesReadableOutputs) {
  const fs::path dir = temp_dir("write");
  phantom::write_phantom(dir, plain(), small_options());
  const volume::Volume t1 = volume::read_volume(dir / "t1.nii.gz");
  const volume::Volume labels = volume::read_volume(dir / "labels.nii.gz");
  EXPECT_EQ(t1.voxels, plain().t1.voxels);
  EXPECT_EQ(labels.voxels, plain().labels.voxels);
  EXPECT_TRUE(t1.geometry.voxel_to_ras.isApprox(plain().t1.geometry.voxel_to_ras, 1e-6));
  std::ifstream in(dir / "sulci.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["sulci"].size(), plain().sulci.size());
  EXPECT_EQ(j["seed"].get<std::uint64_t>(), small_options().seed);
  for (std::size_t i = 0; i < plain().sulci.size(); ++i) {
    const auto& s = plain().sulci[i];
    const auto& js = j["sulci"][i];
    EXPECT_EQ(js["id"].get<int>(), s.id);
    EXPECT_EQ(js["neighbours"].get<std::vector<int>>(), s.neighbours);
    EXPECT_TRUE(json_v3(js["centroid"]).isApprox(s.centroid));
    EXPECT_EQ(js["centre_line"].size(), s.centre_line.size());
  }
  fs::remove_all(dir);
}

TEST(Phantom, ValidateRejectsBadOptions) {
  EXPECT_NO_THROW(PhantomOptions{}.validate());
  auto bad = [](auto change) {
    PhantomOptions o;
    change(o);
    return o;
  };
  EXPECT_THROW(bad([](PhantomOptions& o) { o.sulci = 5; }).validate(), InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.sulci = 31; }).validate(), InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.noise = -0.01; }).validate(), InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.noise = std::nan(""); }).validate(), InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.bias = 0.6; }).validate(), InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.deform_mm = -1; }).validate(), InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.deform_mm = 11; }).validate(), InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.voxel_mm = 0.3; }).validate(), InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.spacing = Eigen::Vector3d(1, 0, 1); }).validate(),
               InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.oblique_deg = 200; }).validate(), InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.semi_axes_mm = Eigen::Vector3d(30, 85, 60); }).validate(),
               InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.grey_mm = 1.0; }).validate(), InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.csf_mm = 0.2; }).validate(), InvalidInputError);
  EXPECT_THROW(bad([](PhantomOptions& o) { o.grey_intensity = 120; }).validate(), InvalidInputError);
  EXPECT_THROW(phantom::make_phantom(bad([](PhantomOptions& o) { o.sulci = 31; })), InvalidInputError);
}
