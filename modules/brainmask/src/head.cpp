// A head's brain: the Colin27 template read once, carried onto the patient by an affine
// registration of its head, and refined by the patient's own tissues.
#include "head.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/volume/io.h"
#include "brainmatch/volume/isovalue.h"
#include "brainmatch/volume/resample.h"
#include "itk_steps.h"
#include "voxels.h"

namespace brainmatch::brainmask::detail {

namespace fs = std::filesystem;

namespace {

constexpr double kWorkSpacingMm = 3.0;  // registration grid
constexpr int kCrownSteps = 2;          // voxel steps by which the envelope regains its tissue

// Means of the three Otsu classes of `values`.
struct Tissues {
  double csf = 0, grey = 0, white = 0;
};

Tissues three_classes(const std::vector<float>& values) {
  const double lo = percentile(values, 0.5), hi = percentile(values, 99.5);
  if (!(hi > lo)) throw InvalidInputError("no intensity contrast inside the brain");
  std::vector<double> counts, centres;
  histogram(values, lo, hi, 128, &counts, &centres);
  const auto split = volume::otsu_split(counts, centres, 3);
  double s[3] = {0, 0, 0}, n[3] = {0, 0, 0};
  for (int b = 0; b < 128; ++b) {
    const int c = b < split[0] ? 0 : (b < split[1] ? 1 : 2);
    s[c] += counts[b] * centres[b];
    n[c] += counts[b];
  }
  Tissues t;
  t.csf = s[0] / std::max(1.0, n[0]);
  t.grey = s[1] / std::max(1.0, n[1]);
  t.white = s[2] / std::max(1.0, n[2]);
  return t;
}

Eigen::Vector3d world_of(const volume::VolumeGeometry& g, std::size_t q) {
  const std::size_t nx = g.size[0], ny = g.size[1];
  const std::size_t i = q % nx, j = (q / nx) % ny, k = q / (nx * ny);  // voxel indices
  return g.to_world(Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)));
}

// Centre of the upper 110 mm of a foreground (world z up): the same head part whatever the
// field of view holds below it (neck, shoulders), to start the registration.
Eigen::Vector3d upper_centre(const volume::VolumeGeometry& g, const Bits& fg) {
  double top = -1e300;
  for (std::size_t q = 0; q < fg.size(); ++q)
    if (fg[q]) top = std::max(top, world_of(g, q)[2]);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double n = 0;
  for (std::size_t q = 0; q < fg.size(); ++q)
    if (fg[q]) {
      const Eigen::Vector3d p = world_of(g, q);
      if (p[2] > top - 110.0) {
        sum += p;
        n += 1;
      }
    }
  return n > 0 ? Eigen::Vector3d(sum / n) : Eigen::Vector3d::Zero();
}

Template load_template(const BrainMaskOptions& o, int threads) {
  Template t;
  for (const auto& p : {o.template_head, o.template_brain})
    if (!fs::exists(p))
      throw InvalidInputError(p.string() +
                              ": the head template is missing; install Debian's mricron-data (scripts/setup) "
                              "or pass --skull-strip no for a skull-stripped image");
  volume::Volume head, bet;  // read side by side (each inflates its own gzip stream)
  run_jobs({[&] { head = volume::read_volume(o.template_head); },
            [&] { bet = volume::read_volume(o.template_brain); }},
           threads);
  if (bet.geometry.size != head.geometry.size)
    throw InvalidInputError(o.template_brain.string() + ": not on the grid of " + o.template_head.string());
  const Grid g = grid_of(head.geometry);
  // The brain and the head are independent: one job each.
  const std::vector<std::function<void()>> jobs = {
      [&] {
        Bits b(bet.voxels.size());
        for (std::size_t q = 0; q < b.size(); ++q) b[q] = bet.voxels[q] > 0;
        b = fill_holes(largest_component(b, g), g);
        t.brain_float.geometry = head.geometry;
        t.brain_float.voxels.assign(b.begin(), b.end());
        t.brain_box = bounding_box(b, g);
      },
      [&] {
        t.upper_centre = upper_centre(head.geometry, foreground_mask(head, estimate_background(head)).inside);
        t.head_work = volume::resample_mean(head, volume::working_grid(head.geometry, kWorkSpacingMm));
      }};
  run_jobs(jobs, threads);
  return t;
}

}  // namespace

const std::shared_future<Template>& the_template(const BrainMaskOptions& o, int threads) {
  static const std::shared_future<Template> future =
      std::async(std::launch::async, [o, threads] { return load_template(o, threads); }).share();
  return future;
}

Bits register_prior(const volume::Volume& t1, const Bits& fg, const Template& tpl, int threads,
                    RegistrationReport* report) {
  // The registration sees the head, not the empty corners of an oblique field of view: its
  // grid covers the foreground's voxel box grown by 15 mm.
  const auto& gs = t1.geometry.size;
  const Box fg_box = bounding_box(fg, grid_of(t1.geometry));
  volume::VolumeGeometry box = t1.geometry;
  const Eigen::Vector3d spacing = t1.geometry.spacing();
  Eigen::Vector3d shift;
  for (int a = 0; a < 3; ++a) {
    const int margin = static_cast<int>(std::ceil(15.0 / spacing[a]));
    const int first = std::max(0, fg_box.lo[a] - margin), last = std::min(gs[a] - 1, fg_box.hi[a] + margin);
    box.size[a] = std::max(1, last - first + 1);
    shift[a] = first;
  }
  box.voxel_to_ras.topRightCorner<3, 1>() = t1.geometry.to_world(shift);
  const auto fixed_grid = volume::working_grid(box, kWorkSpacingMm);
  const volume::Volume fixed = volume::resample_mean(t1, fixed_grid);
  Eigen::Matrix4d initial = Eigen::Matrix4d::Identity();
  initial.topRightCorner<3, 1>() = tpl.upper_centre - upper_centre(t1.geometry, fg);
  const AffineFit fit = register_affine(fixed, tpl.head_work, initial);
  report->ran = true;
  report->metric = fit.metric;
  report->iterations = fit.iterations;
  report->scale = std::cbrt(std::abs(fit.fixed_to_moving.topLeftCorner<3, 3>().determinant()));
  report->affine.clear();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) report->affine.push_back(fit.fixed_to_moving(r, c));
  const auto& g = t1.geometry;
  Bits prior(g.voxel_count(), 0);
  const Eigen::Matrix4d to_tpl_voxel =
      tpl.brain_float.geometry.voxel_to_ras.inverse() * fit.fixed_to_moving * g.voxel_to_ras;
  const Eigen::Matrix3d m = to_tpl_voxel.topLeftCorner<3, 3>();
  const Eigen::Vector3d off = to_tpl_voxel.topRightCorner<3, 1>();
  const auto& ts = tpl.brain_float.geometry.size;
  // Only the patient voxels that map into the template brain's box (grown by a voxel, where
  // the interpolation still sees it) can be inside: the box's corners mapped back bound them.
  const Eigen::Matrix4d to_patient = to_tpl_voxel.inverse();
  std::array<int, 3> lo = g.size, hi{-1, -1, -1};
  for (int corner = 0; corner < 8; ++corner) {
    Eigen::Vector4d c(1, 1, 1, 1);
    for (int a = 0; a < 3; ++a)
      c[a] = (corner >> a) & 1 ? tpl.brain_box.hi[a] + 1.0 : tpl.brain_box.lo[a] - 1.0;
    const Eigen::Vector4d p = to_patient * c;
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], std::max(0, static_cast<int>(std::floor(p[a])) - 1));
      hi[a] = std::max(hi[a], std::min(g.size[a] - 1, static_cast<int>(std::ceil(p[a])) + 1));
    }
  }
  run_ranges(std::max(0, hi[2] - lo[2] + 1), 16, threads, [&](long long k0, long long k1) {
    for (long long k = lo[2] + k0; k < lo[2] + k1; ++k)
      for (int j = lo[1]; j <= hi[1]; ++j)
        for (int i = lo[0]; i <= hi[0]; ++i) {
          const Eigen::Vector3d ijk = m * Eigen::Vector3d(i, j, static_cast<double>(k)) + off;
          bool in = true;
          for (int a = 0; a < 3; ++a) in = in && ijk[a] >= 0 && ijk[a] <= ts[a] - 1;
          if (in && volume::interpolate_voxel(tpl.brain_float, ijk) >= 0.5)
            prior[t1.index(i, j, static_cast<int>(k))] = 1;
        }
  });
  report->prior_ml = static_cast<double>(std::count(prior.begin(), prior.end(), 1)) * voxel_ml(g);
  return prior;
}

PriorZones prior_zones(const volume::VolumeGeometry& g, const Bits& prior, int threads) {
  const Grid grid = grid_of(g);
  return {erode(prior, grid, 6.0, threads), dilate(prior, grid, 15.0, threads)};
}

Bits refine_prior(const volume::Volume& t1, const Bits& prior, const PriorZones& zones, int threads,
                  Bits* tissue_only) {
  const Grid grid = grid_of(t1.geometry);
  const std::size_t n = prior.size();
  const Bits& core = zones.core;
  const Bits& zone = zones.zone;
  std::vector<float> values;
  for (std::size_t q = 0; q < n; ++q)
    if (core[q]) values.push_back(t1.voxels[q]);
  if (values.size() < 1000) throw InvalidInputError("the carried template brain is too small");
  const Tissues t = three_classes(values);
  // Brighter than CSF (40 % of the way to grey: the dimmer cerebellar cortex stays in) and
  // darker than fat; inside the prior itself anything above a quarter of the way is brain.
  const double lo = t.csf + 0.4 * (t.grey - t.csf), hi = t.white + 2.0 * (t.white - t.grey);
  const double lo_prior = t.csf + 0.25 * (t.grey - t.csf);
  Bits tissue(n), prior_tissue(n);
  for (std::size_t q = 0; q < n; ++q) {
    const float v = t1.voxels[q];
    tissue[q] = zone[q] && v > lo && v < hi;
    prior_tissue[q] = prior[q] && v > lo_prior && v < hi;
  }
  const Bits eroded = erode(tissue, grid, 3.0, threads);
  std::vector<long long> sizes;
  const auto label = components(eroded, grid, &sizes);
  std::vector<long long> overlap(sizes.size(), 0);
  for (std::size_t q = 0; q < n; ++q)
    if (label[q] && core[q]) ++overlap[label[q]];
  const int seed = static_cast<int>(std::max_element(overlap.begin(), overlap.end()) - overlap.begin());
  if (seed == 0 || overlap[seed] == 0)
    throw InvalidInputError("no brain tissue inside the carried template brain");
  Bits grown(n);
  for (std::size_t q = 0; q < n; ++q) grown[q] = label[q] == seed;
  grown = dilate(grown, grid, 3.5, threads);
  for (std::size_t q = 0; q < n; ++q) grown[q] = (grown[q] && tissue[q]) || (core[q] && prior_tissue[q]);
  const Bits brain = largest_component(grown, grid);
  // The prior's tissue touching it.
  Bits joined(n);
  for (std::size_t q = 0; q < n; ++q) joined[q] = brain[q] || prior_tissue[q];
  const auto jl = components(joined, grid, &sizes);
  int keep = 0;
  for (std::size_t q = 0; q < n && keep == 0; ++q)
    if (brain[q]) keep = jl[q];
  for (std::size_t q = 0; q < n; ++q) joined[q] = jl[q] == keep;
  Bits closed = close(joined, grid, 6.0, threads);
  for (std::size_t q = 0; q < n; ++q) closed[q] = closed[q] && zone[q];
  Bits envelope = largest_component(fill_holes(closed, grid), grid);
  // Gyral crowns the erosion cut off: the seed piece grows back by only 3.5 mm, so a convex
  // tip of tissue thinner than the erosion stays out unless the prior holds it. The tissue
  // within two voxel steps of the envelope joins it (OASIS-TRT-20 brains given Colin27's head,
  // 12 pairs, restricted Dice against the stripped brain's: -0.023 -> -0.013 mean, worst -0.036
  // -> -0.024; the moved Colin27 heads' labels stay >= 97.4 % inside their brains; on Colin27's
  // own head it adds 19 ml, in 1-2 mm shells, the largest 2 ml at the skull base by the medial
  // temporal lobes and along the midline at the vertex; docs/brainmask.md).
  {
    const Bits crowns = grow_within(envelope, tissue, grid, kCrownSteps);
    for (std::size_t q = 0; q < n; ++q) envelope[q] = envelope[q] || crowns[q];
  }
  // The tissue the rest of the pipeline sees: the envelope less its CSF open to the outside
  // (dark voxels connected to the envelope's exterior through dark voxels), as in an image
  // stripped at the pial surface; enclosed CSF (the ventricles) stays.
  Bits outer_dark(n);
  // Dark: at most `lo`. Keeping more of the cortex's darker rim (dark = 0.2 of the way from CSF
  // to grey) brought OASIS heads closer to their stripped brains (8 pairs, restricted Dice
  // against the stripped brain's: -0.012 mean against -0.019), but painted the moved Colin27
  // head's labels outside its brain (96.1 % inside, against >= 97 % required): not kept.
  for (std::size_t q = 0; q < n; ++q) outer_dark[q] = !envelope[q] || t1.voxels[q] <= lo;
  Bits outside(n, 0);
  {
    std::vector<long long> dsz;
    const auto dl = components(outer_dark, grid, &dsz);
    std::vector<std::uint8_t> touches(dsz.size(), 0);
    for (std::size_t q = 0; q < n; ++q)
      if (dl[q] && !envelope[q]) touches[dl[q]] = 1;
    for (std::size_t q = 0; q < n; ++q) outside[q] = dl[q] && touches[dl[q]];
  }
  tissue_only->assign(n, 0);
  for (std::size_t q = 0; q < n; ++q) (*tissue_only)[q] = envelope[q] && !outside[q];
  return envelope;
}

}  // namespace brainmatch::brainmask::detail
