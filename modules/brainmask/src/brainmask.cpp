// The front end: head-or-brain evidence, the stripped image's foreground, a head's brain by
// template registration and tissue refinement, N4 inside the brain, and the masking.
#include "brainmatch/brainmask/brainmask.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <future>
#include <numeric>

#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/volume/io.h"
#include "brainmatch/volume/isovalue.h"
#include "brainmatch/volume/resample.h"
#include "brainmatch/volume/smooth.h"
#include "itk_steps.h"
#include "morphology.h"

namespace brainmatch::brainmask {

namespace fs = std::filesystem;
using detail::Bits;
using detail::Grid;

namespace {

constexpr double kWorkSpacingMm = 3.0;  // registration grid
// N4 grid: the field is smooth (tens of cm). A planted field left after N4 (p2-p98 spread;
// Colin27 stripped, noisy, oblique, 14.2 % planted): 2.3 % on 8 mm, 1.7 % on 10 mm, 2.0 % on
// 12 mm. Restricted Dice over all 20 ordered OASIS-TRT-20 pairs: 0.7380 (8 mm), 0.7411
// (10 mm), 0.7355 (12 mm). 10 mm fits N4 to 2/3 of 8 mm's points.
constexpr double kBiasSpacingMm = 10.0;
// Fields spreading less than this over the brain are not applied: on the planted-sulcus
// phantoms (bias 0.05) N4 finds 7-8 % and applying it lost 1-3 of their 42 graph edges; on
// OASIS-TRT-20 it finds 7-24 % (applied from 6 %: bench-transfer restricted 0.741, from 10 %:
// 0.737, without N4 0.734).
constexpr double kMinBiasSpread = 0.10;

Grid grid_of(const volume::VolumeGeometry& g) {
  Grid grid;
  grid.size = g.size;
  grid.spacing = g.spacing();
  return grid;
}

double voxel_ml(const volume::VolumeGeometry& g) {
  return std::abs(g.voxel_to_ras.topLeftCorner<3, 3>().determinant()) / 1000.0;
}

double percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<long>(std::floor(q / 100.0 * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

// Histogram of `values` over [lo, hi] in `bins` bins (ends clamped) and their centres.
void histogram(const std::vector<float>& values, double lo, double hi, int bins, std::vector<double>* counts,
               std::vector<double>* centres) {
  counts->assign(bins, 0.0);
  centres->resize(bins);
  const double w = (hi - lo) / bins;
  for (int b = 0; b < bins; ++b) (*centres)[b] = lo + (b + 0.5) * w;
  for (float v : values) {
    const int b = std::clamp(static_cast<int>(std::floor((v - lo) / w)), 0, bins - 1);
    (*counts)[b] += 1;
  }
}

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

Mask make_mask(const volume::VolumeGeometry& g, Bits bits) {
  Mask m;
  m.geometry = g;
  m.inside = std::move(bits);
  return m;
}

// The head template: Colin27's head and its brain.
struct Template {
  volume::Volume brain_float;  // ch2bet > 0, holes filled, as 0/1 on ch2's grid
  detail::Box brain_box;  // its voxels' bounding box
  Eigen::Vector3d upper_centre = Eigen::Vector3d::Zero();
  volume::Volume head_work;  // ch2 on the registration grid
};

Template load_template(const BrainMaskOptions& o, int threads) {
  Template t;
  for (const auto& p : {o.template_head, o.template_brain})
    if (!fs::exists(p))
      throw InvalidInputError(p.string() +
                              ": the head template is missing; install Debian's mricron-data (scripts/setup) "
                              "or pass --skull-strip no for a skull-stripped image");
  volume::Volume head, bet;  // read side by side (each inflates its own gzip stream)
  run_jobs({[&] { head = volume::read_volume(o.template_head); }, [&] { bet = volume::read_volume(o.template_brain); }},
           threads);
  if (bet.geometry.size != head.geometry.size)
    throw InvalidInputError(o.template_brain.string() + ": not on the grid of " + o.template_head.string());
  const Grid g = grid_of(head.geometry);
  // The brain and the head are independent: one job each.
  const std::vector<std::function<void()>> jobs = {
      [&] {
        Bits b(bet.voxels.size());
        for (std::size_t q = 0; q < b.size(); ++q) b[q] = bet.voxels[q] > 0;
        b = detail::fill_holes(detail::largest_component(b, g), g);
        t.brain_float.geometry = head.geometry;
        t.brain_float.voxels.assign(b.begin(), b.end());
        t.brain_box = detail::bounding_box(b, g);
      },
      [&] {
        t.upper_centre = upper_centre(head.geometry, foreground_mask(head, estimate_background(head)).inside);
        t.head_work = volume::resample_mean(head, volume::working_grid(head.geometry, kWorkSpacingMm));
      }};
  run_jobs(jobs, threads);
  return t;
}

// The template of the process, read once on a thread of its own from the first call's paths
// (one per run in practice); an error reading it is thrown by get(), so an image that turns out
// to be a stripped brain never sees it.
const std::shared_future<Template>& the_template(const BrainMaskOptions& o, int threads) {
  static const std::shared_future<Template> future =
      std::async(std::launch::async, [o, threads] { return load_template(o, threads); }).share();
  return future;
}

volume::Volume bits_volume(const volume::VolumeGeometry& g, const Bits& bits) {
  volume::Volume v;
  v.geometry = g;
  v.voxels.assign(bits.begin(), bits.end());
  return v;
}

// The template brain carried onto the patient grid through an affine registration of the
// template head onto the patient's head.
Bits register_prior(const volume::Volume& t1, const Bits& fg, const Template& tpl, int threads,
                    RegistrationReport* report) {
  // The registration sees the head, not the empty corners of an oblique field of view: its
  // grid covers the foreground's voxel box grown by 15 mm.
  const auto& gs = t1.geometry.size;
  const detail::Box fg_box = detail::bounding_box(fg, grid_of(t1.geometry));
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
  const detail::AffineFit fit = detail::register_affine(fixed, tpl.head_work, initial);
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

// The brain of a head from the carried template brain and the patient's own tissues:
// voxels brighter than CSF and darker than fat within 15 mm of the prior ("tissue"), cut
// from the scalp, muscles and dura by a 3 mm erosion; the piece that overlaps the prior's
// core most is grown back within the tissue and joined by the core's own tissue (deep grey
// matter, the ventricles' walls) and the prior's tissue connected to it; then closed by 6 mm
// (sulcal and basal CSF under the envelope; 4 mm kept 98.8 % of a moved Colin27's brain, 6 mm
// 99.3 %), holes filled (ventricles), the largest component kept.
// Nothing dark joins it, so the skull and the CSF around the brain keep it from the scalp.
// What of the prior the refinement needs before it sees intensities: its core (6 mm in) and
// the zone it may reach (15 mm out).
struct PriorZones {
  Bits core, zone;
};

PriorZones prior_zones(const volume::VolumeGeometry& g, const Bits& prior, int threads) {
  const Grid grid = grid_of(g);
  return {detail::erode(prior, grid, 6.0, threads), detail::dilate(prior, grid, 15.0, threads)};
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
  const Bits eroded = detail::erode(tissue, grid, 3.0, threads);
  std::vector<long long> sizes;
  const auto label = detail::components(eroded, grid, &sizes);
  std::vector<long long> overlap(sizes.size(), 0);
  for (std::size_t q = 0; q < n; ++q)
    if (label[q] && core[q]) ++overlap[label[q]];
  const int seed = static_cast<int>(std::max_element(overlap.begin(), overlap.end()) - overlap.begin());
  if (seed == 0 || overlap[seed] == 0)
    throw InvalidInputError("no brain tissue inside the carried template brain");
  Bits grown(n);
  for (std::size_t q = 0; q < n; ++q) grown[q] = label[q] == seed;
  grown = detail::dilate(grown, grid, 3.5, threads);
  for (std::size_t q = 0; q < n; ++q) grown[q] = (grown[q] && tissue[q]) || (core[q] && prior_tissue[q]);
  const Bits brain = detail::largest_component(grown, grid);
  // The prior's tissue touching it.
  Bits joined(n);
  for (std::size_t q = 0; q < n; ++q) joined[q] = brain[q] || prior_tissue[q];
  const auto jl = detail::components(joined, grid, &sizes);
  int keep = 0;
  for (std::size_t q = 0; q < n && keep == 0; ++q)
    if (brain[q]) keep = jl[q];
  for (std::size_t q = 0; q < n; ++q) joined[q] = jl[q] == keep;
  Bits closed = detail::close(joined, grid, 6.0, threads);
  for (std::size_t q = 0; q < n; ++q) closed[q] = closed[q] && zone[q];
  Bits envelope = detail::largest_component(detail::fill_holes(closed, grid), grid);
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
    const auto dl = detail::components(outer_dark, grid, &dsz);
    std::vector<std::uint8_t> touches(dsz.size(), 0);
    for (std::size_t q = 0; q < n; ++q)
      if (dl[q] && !envelope[q]) touches[dl[q]] = 1;
    for (std::size_t q = 0; q < n; ++q) outside[q] = dl[q] && touches[dl[q]];
  }
  tissue_only->assign(n, 0);
  for (std::size_t q = 0; q < n; ++q) (*tissue_only)[q] = envelope[q] && !outside[q];
  return envelope;
}

// N4 on the working grid inside `brain`; divides `t1` by the field. Returns the report.
BiasReport correct_bias(volume::Volume& t1, const Bits& brain, int threads) {
  BiasReport r;
  const auto grid = volume::working_grid(t1.geometry, kBiasSpacingMm);
  // The mean over the brain's voxels only in each cell: a plain mean darkens the cells at the
  // brain's edge with the background, a rim N4 would take for part of the field.
  volume::Volume inside_only = bits_volume(t1.geometry, brain);
  for (std::size_t q = 0; q < inside_only.voxels.size(); ++q) inside_only.voxels[q] *= t1.voxels[q];
  volume::Volume work = volume::resample_mean(inside_only, grid);
  const volume::Volume wmask = volume::resample_mean(bits_volume(t1.geometry, brain), grid);
  std::vector<std::uint8_t> m(wmask.voxels.size());
  long long n = 0;
  for (std::size_t q = 0; q < m.size(); ++q) {
    if (wmask.voxels[q] > 0) work.voxels[q] /= wmask.voxels[q];
    m[q] = wmask.voxels[q] >= 0.5f && work.voxels[q] > 0;  // N4 takes logarithms
    n += m[q];
  }
  if (n < 100) {
    r.skipped_because = "the brain is too small for N4 on a 10 mm grid";
    return r;
  }
  volume::Volume log_field = detail::n4_log_field(work, m);
  // The field's spread over the brain (2nd to 98th percentile), normalised to median 1 so
  // the intensities keep their scale.
  std::vector<float> inside;
  for (std::size_t q = 0; q < m.size(); ++q)
    if (m[q]) inside.push_back(log_field.voxels[q]);
  const double median = percentile(inside, 50);
  r.field_p2 = std::exp(percentile(inside, 2) - median);
  r.field_p98 = std::exp(percentile(inside, 98) - median);
  if (r.field_p98 / r.field_p2 - 1.0 < kMinBiasSpread) {
    r.skipped_because = "the estimated field varies by less than 10 % over the brain, within N4's own error";
    return r;
  }
  for (auto& v : log_field.voxels) v = static_cast<float>(v - median);
  const auto& g = t1.geometry;
  const Eigen::Matrix4d to_work = grid.voxel_to_ras.inverse() * g.voxel_to_ras;
  run_ranges(g.size[2], 16, threads, [&](long long k0, long long k1) {  // disjoint slabs
    for (long long k = k0; k < k1; ++k)
      for (int j = 0; j < g.size[1]; ++j)
        for (int i = 0; i < g.size[0]; ++i) {
          const Eigen::Vector3d ijk =
              to_work.topLeftCorner<3, 3>() * Eigen::Vector3d(i, j, static_cast<double>(k)) +
              to_work.topRightCorner<3, 1>();
          const double f = std::exp(volume::interpolate_voxel(log_field, ijk));
          const std::size_t q = t1.index(i, j, static_cast<int>(k));
          t1.voxels[q] = static_cast<float>(t1.voxels[q] / f);
        }
  });
  r.applied = true;
  return r;
}

}  // namespace

const char* skull_strip_name(SkullStrip mode) {
  switch (mode) {
    case SkullStrip::kAuto:
      return "auto";
    case SkullStrip::kYes:
      return "yes";
    case SkullStrip::kNo:
      return "no";
  }
  return "auto";
}

void BrainMaskOptions::validate() const {
  if (!mask_file.empty() && !fs::exists(mask_file))
    throw InvalidInputError(mask_file.string() +
                            ": --brain-mask file not found; give an existing mask image");
}

long long Mask::count() const { return std::count(inside.begin(), inside.end(), std::uint8_t{1}); }

double Mask::volume_ml() const { return static_cast<double>(count()) * voxel_ml(geometry); }

double dice(const Mask& a, const Mask& b) {
  if (a.inside.size() != b.inside.size()) throw InvalidInputError("dice: masks on different grids");
  long long both = 0, na = 0, nb = 0;
  for (std::size_t q = 0; q < a.inside.size(); ++q) {
    na += a.inside[q];
    nb += b.inside[q];
    both += a.inside[q] && b.inside[q];
  }
  return na + nb > 0 ? 2.0 * static_cast<double>(both) / static_cast<double>(na + nb) : 1.0;
}

volume::Volume mask_volume(const Mask& mask) { return bits_volume(mask.geometry, mask.inside); }

double estimate_background(const volume::Volume& t1) {
  const auto& s = t1.geometry.size;
  std::vector<float> border;
  for (int k = 0; k < s[2]; ++k)
    for (int j = 0; j < s[1]; ++j)
      for (int i = 0; i < s[0]; ++i) {
        if (i == 0 || j == 0 || k == 0 || i == s[0] - 1 || j == s[1] - 1 || k == s[2] - 1)
          border.push_back(t1.at(i, j, k));
        else if (j > 0 && j < s[1] - 1 && k > 0 && k < s[2] - 1)
          i = s[0] - 2;
      }
  // The image's 2-class Otsu threshold separates the background (and dark tissue) from the
  // rest; border voxels below it are background noise.
  const double lo = *std::min_element(t1.voxels.begin(), t1.voxels.end());
  const double hi = percentile(t1.voxels, 99.9);
  if (!(hi > lo)) return lo;
  std::vector<double> counts, centres;
  histogram(t1.voxels, lo, hi, 256, &counts, &centres);
  const double otsu = lo + volume::otsu_split(counts, centres, 2)[0] * (hi - lo) / 256;
  std::vector<float> dark;
  for (float v : border)
    if (v < otsu) dark.push_back(v);
  if (dark.empty()) return lo;
  // Rician noise of zero signal is Rayleigh: its 75th percentile is 1.67 sigma; 4.3 sigma
  // is exceeded by 1e-4 of the background.
  return lo + 2.6 * (percentile(dark, 75) - lo);
}

Mask foreground_mask(const volume::Volume& t1, double background) {
  const auto& g = t1.geometry;
  const Grid grid = grid_of(g);
  Bits fg(t1.voxels.size());
  const double lo = *std::min_element(t1.voxels.begin(), t1.voxels.end());
  if (background > lo) {
    // Noisy background: threshold the smoothed image (the noise is 2.5x weaker there).
    const volume::Volume s = volume::smooth(t1);
    for (std::size_t q = 0; q < fg.size(); ++q) fg[q] = s.voxels[q] > background;
  } else {
    for (std::size_t q = 0; q < fg.size(); ++q) fg[q] = t1.voxels[q] > background;
  }
  // Holes first: a scalp above a dark skull encloses the brain, and the head is one object.
  return make_mask(g, detail::largest_component(detail::fill_holes(fg, grid), grid));
}

HeadEvidence measure_head_evidence(const volume::Volume& t1, Mask* foreground, int threads,
                                   const std::function<void(const Mask&)>& on_foreground) {
  HeadEvidence e;
  e.background_level = estimate_background(t1);
  Mask fg = foreground_mask(t1, e.background_level);
  if (on_foreground) on_foreground(fg);
  e.foreground_ml = fg.volume_ml();
  e.foreground_share = static_cast<double>(fg.count()) / static_cast<double>(fg.inside.size());
  const Grid grid = grid_of(t1.geometry);
  const double half = 0.5 * grid.spacing.minCoeff();
  const auto cap = static_cast<float>((40.0 + half) * (40.0 + half));  // deeper than the shells: +inf
  const auto d2 = detail::squared_distance(fg.inside, grid, 0, threads, cap);
  std::vector<std::vector<float>> shells(40);
  for (std::size_t q = 0; q < d2.size(); ++q) {
    if (!fg.inside[q]) continue;
    const double d = std::sqrt(d2[q]) - half;
    if (!(d >= 0 && d < 40)) continue;
    shells[static_cast<int>(std::floor(d))].push_back(t1.voxels[q]);
  }
  // A head's profile inward: bright scalp, dark skull and CSF, then the bright brain again
  // (20-40 mm deep). A T2-like stripped brain is bright at its edge and stays darker inside.
  double outer = 0, inner = 1e300, deep = 0;
  for (int b = 0; b < 40; ++b) {
    if (shells[b].size() < 100) continue;
    const double m = percentile(shells[b], 50);
    if (b < 3) outer = std::max(outer, m);
    if (b >= 3 && b < 20) inner = std::min(inner, m);
    if (b >= 20) deep = std::max(deep, m);
  }
  e.shell_dip = outer > 0 && inner < 1e300 ? inner / outer : 1.0;
  e.deep_recovery = inner > 0 && inner < 1e300 ? deep / inner : 0.0;
  // Measured: heads (Colin27, moved noisy copies, phantoms) recover 2.4-9.3; an inverted
  // (T2-like) stripped Colin27 1.54.
  const bool dark_layer = e.shell_dip < 0.75 && e.deep_recovery > 1.8;
  const bool large = e.foreground_ml > 2600;
  e.looks_like_head = (dark_layer && e.foreground_ml > 1200) || large;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "foreground %.0f ml (%.0f %% of the field of view), shell dip %.2f, deep recovery %.2f: %s",
                e.foreground_ml, 100 * e.foreground_share, e.shell_dip, e.deep_recovery,
                e.looks_like_head ? (dark_layer ? "a dark layer under the surface (skull): a head"
                                                : "larger than a brain: a head")
                                  : "no dark layer under the surface: a skull-stripped brain");
  e.reason = buf;
  if (foreground) *foreground = std::move(fg);
  return e;
}

Mask read_mask(const fs::path& path, const volume::VolumeGeometry& grid) {
  volume::Volume m;
  try {
    m = volume::read_volume(path);
  } catch (const InvalidInputError& e) {
    throw InvalidInputError(std::string(e.what()) + " (the --brain-mask file)");
  }
  for (auto& v : m.voxels) v = v != 0 ? 1.0f : 0.0f;
  Bits bits(grid.voxel_count(), 0);
  std::size_t q = 0;
  for (int k = 0; k < grid.size[2]; ++k)
    for (int j = 0; j < grid.size[1]; ++j)
      for (int i = 0; i < grid.size[0]; ++i, ++q)
        bits[q] = volume::sample_world(m, grid.to_world(Eigen::Vector3d(i, j, k))) >= 0.5;
  Mask out = make_mask(grid, std::move(bits));
  if (out.count() == 0)
    throw InvalidInputError(
        path.string() +
        ": the --brain-mask covers no voxel of the image; give a mask of this subject's brain");
  return out;
}

ContrastReport assess_contrast(const volume::Volume& t1, const Mask& mask, int threads) {
  ContrastReport c;
  const auto& s = t1.geometry.size;
  const std::size_t sy = static_cast<std::size_t>(s[0]), sz = sy * s[1];
  double n = 0, sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  long long inside = 0, flat = 0;
  for (int k = 1; k + 1 < s[2]; ++k)
    for (int j = 1; j + 1 < s[1]; ++j)
      for (int i = 1; i + 1 < s[0]; ++i) {
        const std::size_t q = t1.index(i, j, k);
        if (!mask.inside[q]) continue;
        const float v = t1.voxels[q];
        ++inside;
        if (v == t1.voxels[q - 1] && v == t1.voxels[q + 1] && v == t1.voxels[q - sy] &&
            v == t1.voxels[q + sy] && v == t1.voxels[q - sz] && v == t1.voxels[q + sz])
          ++flat;
        if (!mask.inside[q + 1]) continue;
        const double a = v, b = t1.voxels[q + 1];
        n += 1;
        sa += a;
        sb += b;
        saa += a * a;
        sbb += b * b;
        sab += a * b;
      }
  if (inside < 1000 || n < 1000) {
    c.problem = "fewer than 1000 brain voxels";
    return c;
  }
  const double va = saa / n - (sa / n) * (sa / n), vb = sbb / n - (sb / n) * (sb / n);
  c.neighbour_correlation = va > 0 && vb > 0 ? (sab / n - (sa / n) * (sb / n)) / std::sqrt(va * vb) : 0.0;
  c.flat_share = static_cast<double>(flat) / static_cast<double>(inside);
  const Grid grid = grid_of(t1.geometry);
  const auto d2 = detail::squared_distance(mask.inside, grid, 0, threads, 64.0f);  // deeper: +inf
  std::vector<float> edge, core, all;
  for (std::size_t q = 0; q < d2.size(); ++q) {
    if (!mask.inside[q]) continue;
    all.push_back(t1.voxels[q]);
    if (d2[q] <= 4.0f) edge.push_back(t1.voxels[q]);
    if (d2[q] >= 64.0f) core.push_back(t1.voxels[q]);
  }
  const double core_median = percentile(core, 50);
  c.edge_to_core = core.size() > 100 && core_median > 0 ? percentile(edge, 50) / core_median : 0.0;
  try {
    const double lo = percentile(all, 0.5), hi = percentile(all, 99.5);
    if (hi > lo) {
      std::vector<double> counts, centres;
      histogram(all, lo, hi, 128, &counts, &centres);
      const auto split = volume::otsu_split(counts, centres, 3);
      double share[3] = {0, 0, 0};
      for (int b = 0; b < 128; ++b) share[b < split[0] ? 0 : (b < split[1] ? 1 : 2)] += counts[b];
      for (double& x : share) c.class_shares.push_back(x / static_cast<double>(all.size()));
    }
  } catch (const InvalidInputError&) {
  }
  {
    std::vector<float> sorted = all;
    std::sort(sorted.begin(), sorted.end());
    c.distinct_values = static_cast<long long>(std::unique(sorted.begin(), sorted.end()) - sorted.begin());
  }
  char buf[200];
  // A noise-free phantom is flat too, but its partial-volume ramps give many distinct values.
  if (c.flat_share > 0.6 && c.distinct_values <= 1000) {
    std::snprintf(
        buf, sizeof buf,
        "%.0f %% of the brain voxels equal all their neighbours: a label map or a mask, not a T1 image",
        100 * c.flat_share);
    c.problem = buf;
  } else if (c.neighbour_correlation < 0.5) {
    std::snprintf(
        buf, sizeof buf,
        "no spatial structure inside the brain (neighbouring voxels correlate %.2f; a T1 gives > 0.9): "
        "noise, not an MR image of a brain",
        c.neighbour_correlation);
    c.problem = buf;
  } else if (c.edge_to_core > 1.05) {
    std::snprintf(
        buf, sizeof buf,
        "the brain's edge is brighter than its core (%.2f): looks like a T2-weighted (or inverted) image",
        c.edge_to_core);
    c.problem = buf;
  }
  return c;
}

std::string labelling_problem(const BrainMask& b) {
  if (b.decision == "none") return "negative intensities: not an MR magnitude image (a T1 has none)";
  char buf[320];
  if (b.brain_ml < kMinBrainMl || b.brain_ml > kMaxBrainMl) {
    std::snprintf(
        buf, sizeof buf,
        "the brain found is %.0f ml, outside the adult range %.0f-%.0f ml (decision: %s; %s): not a "
        "whole adult brain (a crop, a child, wrong voxel sizes, or no brain)",
        b.brain_ml, kMinBrainMl, kMaxBrainMl, b.decision.c_str(), b.evidence.reason.c_str());
    return buf;
  }
  return b.contrast.problem;
}

BrainMask prepare_brain(volume::Volume& t1, const BrainMaskOptions& options, int threads,
                        volume::Volume* as_read_out) {
  options.validate();
  BrainMask r;
  Stopwatch watch;
  auto lap = [&](const char* name) {
    r.stage_seconds.emplace_back(name, watch.seconds());
    watch = Stopwatch();
  };
  const auto [lo_it, hi_it] = std::minmax_element(t1.voxels.begin(), t1.voxels.end());
  if (*lo_it < -0.01 * std::max(std::abs(*lo_it), std::abs(*hi_it))) {
    // Signed fields and other non-magnitude images: nothing to strip or correct.
    r.decision = "none";
    r.evidence.reason = "negative intensities: not an MR magnitude image; the brain-mask stage is off";
    r.bias.skipped_because = "not an MR magnitude image";
    r.mask = make_mask(t1.geometry, Bits(t1.voxels.size(), 1));
    r.brain_ml = r.mask.volume_ml();
    if (as_read_out) *as_read_out = t1;
    return r;
  }
  // A foreground larger than any brain (adult brains: 1000-1800 ml; heads from 3000 ml) is
  // probably a head: the template is then read on its own thread while the profile is measured.
  // Only the time depends on this guess.
  const bool may_strip = options.mask_file.empty() && options.skull_strip != SkullStrip::kNo;
  Mask fg;
  r.evidence = measure_head_evidence(t1, &fg, threads, [&](const Mask& found) {
    if (may_strip && (options.skull_strip == SkullStrip::kYes || found.volume_ml() > 2000)) the_template(options, threads);
  });
  volume::Volume as_read;  // the contrast is judged before N4 smooths away a label map's steps
  as_read.geometry = t1.geometry;
  as_read.voxels = t1.voxels;
  lap("brain_evidence");
  Bits brain, tissue;  // the mask, and what of it the image keeps (tissue: heads only)
  bool head = options.skull_strip == SkullStrip::kYes ||
              (options.skull_strip == SkullStrip::kAuto && r.evidence.looks_like_head);
  if (!options.mask_file.empty()) {
    r.decision = "given";
    brain = read_mask(options.mask_file, t1.geometry).inside;
    head = false;
    lap("brain_mask_file");
  } else if (!head) {
    r.decision = "stripped";
    brain = fg.inside;
  } else {
    r.decision = "head";
    const Template& tpl = the_template(options, threads).get();
    lap("template");
    const Bits prior = register_prior(t1, fg.inside, tpl, threads, &r.registration);
    lap("registration");
    // The refinement's thresholds need the field gone: N4 inside the prior (dilated by 3 mm) on
    // a copy, its zones made beside N4's single-threaded fit. The image itself is then
    // corrected by N4 inside the tissue it keeps, as a stripped brain is: the prior's N4 sees
    // skull and scalp too. OASIS heads, 8 pairs, restricted Dice against the stripped brain's:
    // the prior's N4 kept -0.027 mean (worst -0.040), N4 again inside the tissue -0.019
    // (-0.032), no N4 before the refinement -0.016 (-0.034, with the darker CSF cut below).
    PriorZones zones;
    volume::Volume for_refinement;
    if (options.bias_correction) {
      for_refinement = t1;
      const Bits n4_mask = detail::dilate(prior, grid_of(t1.geometry), 3.0, threads);
      BiasReport first;
      run_jobs({[&] { first = correct_bias(for_refinement, n4_mask, threads); },
                [&] { zones = prior_zones(t1.geometry, prior, 1); }},
               threads);
      lap("bias_correction_prior");
    } else {
      zones = prior_zones(t1.geometry, prior, threads);
    }
    brain = refine_prior(options.bias_correction ? for_refinement : t1, prior, zones, threads, &tissue);
    for_refinement = volume::Volume{};
    r.registration.dice_with_prior = dice(make_mask(t1.geometry, prior), make_mask(t1.geometry, brain));
    lap("refinement");
    if (options.bias_correction) {
      r.bias = correct_bias(t1, tissue, threads);
      lap("bias_correction");
    }
  }
  if (!head) {
    if (options.bias_correction) {
      r.bias = correct_bias(t1, brain, threads);
      lap("bias_correction");
    } else {
      r.bias.skipped_because = "--no-bias-correction";
    }
  } else if (!options.bias_correction) {
    r.bias.skipped_because = "--no-bias-correction";
  }
  r.mask = make_mask(t1.geometry, std::move(brain));
  r.brain_ml = r.mask.volume_ml();
  r.contrast = assess_contrast(as_read, r.mask, threads);
  const auto& keep = tissue.empty() ? r.mask.inside : tissue;
  r.tissue_ml =
      static_cast<double>(std::count(keep.begin(), keep.end(), std::uint8_t{1})) * voxel_ml(t1.geometry);
  const float fill = std::min(0.0f, *std::min_element(t1.voxels.begin(), t1.voxels.end()));
  for (std::size_t q = 0; q < t1.voxels.size(); ++q)
    if (!keep[q]) t1.voxels[q] = fill;
  if (as_read_out) *as_read_out = std::move(as_read);
  return r;
}

}  // namespace brainmatch::brainmask
