// The phantom's options and make_phantom(): body, deformation and bias, grooves, then the grid,
// the voxels, the ground-truth surface, bias and noise.
#include "brainmatch/phantom/phantom.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "brainmatch/core/error.h"
#include "brainmatch/isosurface/marching_cubes.h"
#include "detail.h"
#include "tissue.h"

namespace brainmatch::phantom {

using namespace detail;

void PhantomOptions::validate() const {
  auto fail = [](const std::string& what) { throw InvalidInputError("phantom: " + what); };
  auto finite = [](double v) { return std::isfinite(v); };
  if (sulci < 6 || sulci > 30) fail("--sulci must be 6..30 (got " + std::to_string(sulci) + ")");
  if (!finite(voxel_mm) || voxel_mm < 0.5 || voxel_mm > 2.0) fail("--voxel-mm must be 0.5..2 mm (got " + std::to_string(voxel_mm) + ")");
  const bool spacing_set = !spacing.isZero(0);
  if (spacing_set && !(spacing.allFinite() && spacing.minCoeff() >= 0.5 && spacing.maxCoeff() <= 3.0)) {
    fail("--spacing must be 0.5..3 mm on every axis");
  }
  if (!finite(oblique_deg) || std::abs(oblique_deg) > 180) fail("--oblique-deg must be -180..180");
  if (!finite(noise) || noise < 0 || noise > 0.5)
    fail("--noise must be 0..0.5 (a fraction of the white intensity)");
  if (!finite(bias) || bias < 0 || bias > 0.5) fail("--bias must be 0..0.5");
  if (!finite(deform_mm) || deform_mm < 0 || deform_mm > 10) fail("--deform-mm must be 0..10 mm");
  if (!semi_axes_mm.allFinite() || semi_axes_mm.minCoeff() < 40 || semi_axes_mm.maxCoeff() > 120) {
    fail("semi_axes_mm must be 40..120 mm each");
  }
  if (!finite(grey_mm) || grey_mm < 1.5 || grey_mm > 4) fail("grey_mm must be 1.5..4");
  if (!finite(csf_mm) || csf_mm < 0.5 || csf_mm > 4) fail("csf_mm must be 0.5..4");
  if (!(finite(white_intensity) && finite(grey_intensity) && finite(csf_intensity) &&
        white_intensity > grey_intensity && grey_intensity > csf_intensity && csf_intensity > 0)) {
    fail("intensities must satisfy white > grey > csf > 0");
  }
}

Eigen::Vector3d PhantomOptions::grid_spacing() const {
  return spacing.isZero(0) ? Vector3d::Constant(voxel_mm) : spacing;
}

double bias_field(const BiasParams& bias, const Eigen::Vector3d& x) {
  const BiasParams& b = bias;
  const Vector3d q = (x - b.centre).cwiseQuotient(b.scale);
  const double m[6] = {q.x(), q.y(), q.z(), q.x() * q.y(), q.y() * q.z(), q.z() * q.x()};
  double s = 0;
  for (int i = 0; i < 6; ++i) s += b.coefficients[i] * m[i];
  return 1.0 + b.amplitude * std::clamp(s, -1.0, 1.0);
}

Phantom make_phantom(const PhantomOptions& options) {
  const PhantomOptions& o = options;
  o.validate();
  Phantom ph;
  ph.white_intensity = o.white_intensity;
  ph.grey_intensity = o.grey_intensity;
  ph.csf_intensity = o.csf_intensity;
  const Tissue tissue{o.white_intensity, o.grey_intensity, o.csf_intensity, o.grey_mm, o.csf_mm, o.voxel_mm};
  const double fissure_half_width = o.grey_mm + std::max(o.csf_mm, o.voxel_mm);

  // Body.
  {
    Rng rng(o.seed, Stream::kBody);
    ph.body.semi_axes_mm = o.semi_axes_mm;
    double sum = 0;
    for (auto& c : ph.body.shape) {
      c = rng.uniform(-1.0, 1.0);
      sum += std::abs(c);
    }
    for (auto& c : ph.body.shape) c *= kShapeAmplitude / sum;
  }
  const BodyParams& body = ph.body;

  // Deformation and bias.
  ph.deformation = make_deformation(o, body, tissue.outer());
  const DeformationParams& def = ph.deformation;
  const bool deformed = o.deform_mm > 0;
  {
    Rng rng(o.seed, Stream::kBias);
    double sum = 0;
    for (auto& c : ph.bias.coefficients) {
      c = rng.uniform(-1.0, 1.0);
      sum += std::abs(c);
    }
    for (auto& c : ph.bias.coefficients) c /= sum;
    ph.bias.amplitude = o.bias;
    ph.bias.centre = apply_deformation(def, Vector3d::Zero());
    ph.bias.scale = o.semi_axes_mm + Vector3d::Constant(o.grey_mm + o.csf_mm);
  }

  // Grooves.
  std::vector<Placed> placed;
  std::vector<int> ids;
  {
    Rng rng(o.seed, Stream::kPlacement);
    placed = place_grooves(body, o, rng, &ph.placement_restarts, &ids);
    ph.sulci.resize(placed.size());
    for (std::size_t i = 0; i < placed.size(); ++i) {
      const Groove& g = placed[i].groove;
      PlantedSulcus& s = ph.sulci[ids[i] - 1];
      s.id = ids[i];
      s.centre_line_template = g.main;
      s.branch_template = g.branch;
      s.centre_line_normal_template = g.main_n;
      s.branch_normal_template = g.branch_n;
      s.centre_line_depth_mm = g.main_depth;
      s.branch_depth_mm = g.branch_depth;
      s.branch_junction = g.junction;
      s.width_mm = g.width;
      s.depth_mm = g.depth;
      s.length_mm = g.length;
      s.branch_length_mm = g.branch_length;
      for (const auto& p : g.main) s.centre_line.push_back(apply_deformation(def, p));
      for (const auto& p : g.branch) s.branch.push_back(apply_deformation(def, p));
      if (placed[i].parent >= 0) {
        PlantedSulcus& r = ph.sulci[ids[placed[i].parent] - 1];
        s.neighbours.push_back(ids[placed[i].parent]);
        s.neighbour_gap_mm.push_back(placed[i].parent_gap);
        r.neighbours.push_back(s.id);
        r.neighbour_gap_mm.push_back(placed[i].parent_gap);
      }
    }
    for (auto& s : ph.sulci) {  // neighbours ascending, gaps alongside
      std::vector<std::pair<int, double>> nb;
      for (std::size_t k = 0; k < s.neighbours.size(); ++k)
        nb.emplace_back(s.neighbours[k], s.neighbour_gap_mm[k]);
      std::sort(nb.begin(), nb.end());
      for (std::size_t k = 0; k < nb.size(); ++k) {
        s.neighbours[k] = nb[k].first;
        s.neighbour_gap_mm[k] = nb[k].second;
      }
    }
  }
  // Grooves by id, with their blades.
  std::vector<const Groove*> grooves(ph.sulci.size());
  for (std::size_t i = 0; i < placed.size(); ++i) grooves[ids[i] - 1] = &placed[i].groove;

  // Grid: rotated (and possibly mirrored) axes through the deformed body centre, covering the
  // deformed head plus three voxels.
  const HeadLayers layers{tissue, kSkullFraction * o.white_intensity, kFatFraction * o.white_intensity};
  const double extent = o.head ? layers.outer() : tissue.outer();
  const Vector3d spacing = o.grid_spacing();
  Matrix3d axes =
      Eigen::AngleAxisd(o.oblique_deg * kPi / 180.0, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  if (o.mirrored) axes.col(0) = -axes.col(0);
  const Vector3d centre_world = apply_deformation(def, Vector3d::Zero());
  Vector3d lo = Vector3d::Constant(kInf), hi = Vector3d::Constant(-kInf);
  {
    const int nt = 48, np = 96;
    for (int a = 0; a <= nt; ++a) {
      const double theta = kPi * a / nt;
      for (int b = 0; b < np; ++b) {
        const double phi = 2 * kPi * b / np;
        const Vector3d u(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
        const Vector3d s = project_to_body(body, u);
        const Vector3d x = apply_deformation(def, s + (extent + 0.5 * tissue.ramp) * body_normal(body, s));
        const Vector3d y = axes.transpose() * (x - centre_world);
        lo = lo.cwiseMin(y);
        hi = hi.cwiseMax(y);
      }
    }
  }
  lo -= 3.0 * spacing;
  hi += 3.0 * spacing;
  volume::VolumeGeometry geom;
  for (int k = 0; k < 3; ++k) geom.size[k] = static_cast<int>(std::ceil((hi[k] - lo[k]) / spacing[k])) + 1;
  const Matrix3d linear = axes * spacing.asDiagonal();
  geom.voxel_to_ras.topLeftCorner<3, 3>() = linear;
  geom.voxel_to_ras.topRightCorner<3, 1>() = centre_world + axes * lo;

  // Sample the noise-free image and the labels by pulling every voxel centre back into the
  // template frame.
  volume::Volume clean;
  clean.geometry = geom;
  clean.voxels.assign(geom.voxel_count(), 0.0f);
  ph.labels.geometry = geom;
  ph.labels.voxels.assign(geom.voxel_count(), 0.0f);
  std::vector<Eigen::AlignedBox3d> boxes(grooves.size());
  for (std::size_t g = 0; g < grooves.size(); ++g) {
    const double pad = 0.5 * grooves[g]->width + 0.5 * tissue.ramp + 0.01;
    boxes[g] = grooves[g]->blade.box;
    boxes[g].min() -= Vector3d::Constant(pad);
    boxes[g].max() += Vector3d::Constant(pad);
  }
  const double outer_cut = extent + 0.01;
  const Vector3d skip_axes =
      o.semi_axes_mm * (1.0 + kShapeAmplitude) + Vector3d::Constant(2.0 * (extent + o.deform_mm) + 3.0);
  ph.brain_mask.geometry = geom;
  ph.brain_mask.voxels.assign(geom.voxel_count(), 0.0f);
  std::vector<long long> counts(grooves.size(), 0);
  const Vector3d origin = geom.voxel_to_ras.topRightCorner<3, 1>();
  for (int k = 0; k < geom.size[2]; ++k) {
    for (int j = 0; j < geom.size[1]; ++j) {
      bool warm = false;
      Vector3d disp = Vector3d::Zero();  // x - p of the previous voxel of the row
      for (int i = 0; i < geom.size[0]; ++i) {
        const Vector3d x = origin + linear * Vector3d(i, j, k);
        if ((x - centre_world).cwiseQuotient(skip_axes).squaredNorm() > 1.0) {
          warm = false;
          continue;
        }
        Vector3d p = x;
        if (deformed) {
          p = warm ? invert_from(def, x, x - disp, 1e-4) : invert_deformation(def, x, 1e-4);
          disp = x - p;
          warm = true;
        }
        const double db = body_signed_distance(body, p);
        if (db > outer_cut) continue;
        double gmin = kInf;
        int which = -1;
        for (std::size_t g = 0; g < grooves.size(); ++g) {
          if (!boxes[g].contains(p)) continue;
          const double hw = 0.5 * grooves[g]->width;
          const double sd = soup_distance(grooves[g]->blade, p, hw + tissue.ramp) - hw;
          if (sd < gmin) {
            gmin = sd;
            which = static_cast<int>(g);
          }
        }
        double dw = std::max(db, -gmin);
        if (o.hemispheres) dw = std::max(dw, fissure_half_width - fissure_distance(body, p));
        const std::size_t q = clean.index(i, j, k);
        clean.voxels[q] = static_cast<float>(tissue.intensity(dw) + (o.head ? layers.added(db) : 0.0));
        if (db < o.grey_mm) ph.brain_mask.voxels[q] = 1.0f;
        if (which >= 0 && gmin < 0 && db < 0) {
          ph.labels.voxels[q] = static_cast<float>(which + 1);
          ++counts[which];
        }
      }
    }
  }
  for (std::size_t g = 0; g < ph.sulci.size(); ++g) ph.sulci[g].label_voxels = counts[g];

  // Ground-truth white surface and the groove patches on it.
  ph.white_surface = isosurface::marching_cubes(clean, 0.5 * (o.white_intensity + o.grey_intensity));
  {
    std::vector<Eigen::AlignedBox3d> world_boxes(grooves.size());
    for (std::size_t g = 0; g < grooves.size(); ++g) {
      Eigen::AlignedBox3d b;
      for (std::size_t s = 0; s < grooves[g]->blade.a.size(); ++s) {
        b.extend(apply_deformation(def, grooves[g]->blade.a[s]));
        b.extend(apply_deformation(def, grooves[g]->blade.b[s]));
      }
      const double pad = (0.5 * grooves[g]->width + 1.0) * (1.0 + def.lipschitz) + 1.0;
      b.min() -= Vector3d::Constant(pad);
      b.max() += Vector3d::Constant(pad);
      world_boxes[g] = b;
    }
    std::vector<Vector3d> weighted(grooves.size(), Vector3d::Zero()),
        basin_weighted(grooves.size(), Vector3d::Zero());
    std::vector<double> area(grooves.size(), 0.0), basin_area(grooves.size(), 0.0);
    const auto& m = ph.white_surface;
    for (const auto& f : m.faces) {
      const Vector3d& a = m.vertices[f[0]];
      const Vector3d& b = m.vertices[f[1]];
      const Vector3d& c = m.vertices[f[2]];
      const Vector3d x = (a + b + c) / 3.0;
      bool pulled = false;
      Vector3d p = x;
      int which = -1;
      double best = kInf;
      for (std::size_t g = 0; g < grooves.size(); ++g) {
        if (!world_boxes[g].contains(x)) continue;
        if (!pulled && deformed) p = invert_deformation(def, x, 1e-6);
        pulled = true;
        const double limit = 0.5 * grooves[g]->width + 1.0;
        const double d = soup_distance(grooves[g]->blade, p, limit + 1e-9);
        if (d <= limit && d - limit < best) {
          best = d - limit;
          which = static_cast<int>(g);
        }
      }
      if (which < 0) continue;
      const double fa = 0.5 * (b - a).cross(c - a).norm();
      basin_weighted[which] += fa * x;
      basin_area[which] += fa;
      // The concave part: on the walls or the floor (not the 1 mm band beyond the rim) and at
      // least 1 mm below the body surface (not the rounded rim and lips).
      // (best is the blade distance minus width / 2 + 1 mm.)
      if (best <= -0.5 && body_signed_distance(body, p) <= -1.0) {
        weighted[which] += fa * x;
        area[which] += fa;
      }
    }
    for (std::size_t g = 0; g < grooves.size(); ++g) {
      ph.sulci[g].area_mm2 = area[g];
      ph.sulci[g].centroid = area[g] > 0 ? Vector3d(weighted[g] / area[g]) : Vector3d::Zero();
      ph.sulci[g].basin_area_mm2 = basin_area[g];
      ph.sulci[g].basin_centroid =
          basin_area[g] > 0 ? Vector3d(basin_weighted[g] / basin_area[g]) : Vector3d::Zero();
    }
  }

  // Bias and noise.
  ph.t1 = std::move(clean);
  const bool noisy = o.noise > 0;
  if (o.bias > 0 || noisy) {
    Rng rng(o.seed, Stream::kNoise);
    const double sigma = o.noise * o.white_intensity;
    for (int k = 0; k < geom.size[2]; ++k)
      for (int j = 0; j < geom.size[1]; ++j)
        for (int i = 0; i < geom.size[0]; ++i) {
          const std::size_t q = ph.t1.index(i, j, k);
          double v = ph.t1.voxels[q];
          if (v == 0 && !o.noise_background && !o.head) continue;
          if (o.bias > 0) v *= bias_field(ph.bias, origin + linear * Vector3d(i, j, k));
          if (noisy && o.head) {
            const double re = v + sigma * rng.normal(), im = sigma * rng.normal();
            v = std::sqrt(re * re + im * im);  // Rician: a magnitude image
          } else if (noisy) {
            v += sigma * rng.normal();
          }
          ph.t1.voxels[q] = static_cast<float>(std::max(0.0, v));
        }
  }
  return ph;
}

}  // namespace brainmatch::phantom
