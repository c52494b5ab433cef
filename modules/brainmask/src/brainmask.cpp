// The front end: head-or-brain evidence, the stripped image's foreground, a given mask, N4
// inside the brain, the contrast check and the masking (a head's brain: head.cpp).
#include "brainmatch/brainmask/brainmask.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <future>
#include <numeric>
#include <string>

#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/core/progress.h"
#include "brainmatch/volume/io.h"
#include "brainmatch/volume/isovalue.h"
#include "brainmatch/volume/resample.h"
#include "brainmatch/volume/smooth.h"
#include "head.h"
#include "itk_steps.h"
#include "morphology.h"
#include "voxels.h"

namespace brainmatch::brainmask {

namespace fs = std::filesystem;
using detail::Bits;
using detail::bits_volume;
using detail::Grid;
using detail::grid_of;
using detail::histogram;
using detail::make_mask;
using detail::percentile;
using detail::PriorZones;
using detail::voxel_ml;

namespace {

// N4 grid: the field is smooth (tens of cm). A planted field left after N4 (p2-p98 spread;
// Colin27 stripped, noisy, oblique, 14.2 % planted): 2.3 % on 8 mm, 1.7 % on 10 mm, 2.0 % on
// 12 mm. Restricted Dice over all 20 ordered OASIS-TRT-20 pairs: 0.7380 (8 mm), 0.7411
// (10 mm), 0.7355 (12 mm). 10 mm fits N4 to 2/3 of 8 mm's points.
constexpr double kBiasSpacingMm = 10.0;
// A head's first N4 (inside the carried prior, only for the refinement's tissue thresholds) on a
// coarser grid: 0.87 -> 0.41 s on Colin27's 1 mm head. OASIS-TRT-20 brains given Colin27's
// head, restricted Dice against the same brains stripped, 12 pairs: -0.013 -> -0.010 mean,
// worst -0.024 -> -0.019; the moved Colin27 heads' labels 97.9 / 97.4 % -> 97.5 / 97.4 % inside.
constexpr double kPriorBiasSpacingMm = 15.0;
// Fields spreading less than this over the brain are not applied: on the planted-sulcus
// phantoms (bias 0.05) N4 finds 7-8 % and applying it lost 1-3 of their 42 graph edges; on
// OASIS-TRT-20 it finds 7-24 % (applied from 6 %: bench-transfer restricted 0.741, from 10 %:
// 0.737, without N4 0.734).
constexpr double kMinBiasSpread = 0.10;

// N4's field, fitted on the working grid inside a brain: log field normalised to median 0.
struct BiasFit {
  BiasReport report;
  volume::Volume log_field;  // empty when the field is not applied (report.skipped_because)
};

// N4 on the working grid inside `brain` (t1 is read only).
BiasFit fit_bias(const volume::Volume& t1, const Bits& brain, double spacing_mm = kBiasSpacingMm) {
  BiasFit fit;
  BiasReport& r = fit.report;
  const auto grid = volume::working_grid(t1.geometry, spacing_mm);
  // The mean over the brain's voxels only in each cell: a plain mean darkens the cells at the
  // brain's edge with the background, a rim N4 would take for part of the field.
  volume::Volume work, wmask;
  volume::resample_mean_in_mask(t1, brain, grid, &work, &wmask);
  std::vector<std::uint8_t> m(wmask.voxels.size());
  long long n = 0;
  for (std::size_t q = 0; q < m.size(); ++q) {
    if (wmask.voxels[q] > 0) work.voxels[q] /= wmask.voxels[q];
    m[q] = wmask.voxels[q] >= 0.5f && work.voxels[q] > 0;  // N4 takes logarithms
    n += m[q];
  }
  if (n < 100) {
    r.skipped_because = "the brain is too small for N4 on a " + std::to_string(static_cast<int>(spacing_mm)) + " mm grid";
    return fit;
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
    return fit;
  }
  for (auto& v : log_field.voxels) v = static_cast<float>(v - median);
  fit.log_field = std::move(log_field);
  r.applied = true;
  return fit;
}

// Divides the voxels of `t1` in `where` by the fitted field (the others are not used after:
// the caller blanks them or reads only `where`); the same values as over the whole grid.
void apply_bias(const BiasFit& fit, const Bits& where, int threads, volume::Volume* t1) {
  if (!fit.report.applied) return;
  const auto& g = t1->geometry;
  const Eigen::Matrix4d to_work = fit.log_field.geometry.voxel_to_ras.inverse() * g.voxel_to_ras;
  const detail::Box box = detail::bounding_box(where, grid_of(g));
  if (box.empty()) return;
  run_ranges(box.hi[2] - box.lo[2] + 1, 16, threads, [&](long long k0, long long k1) {  // disjoint slabs
    for (long long k = box.lo[2] + k0; k < box.lo[2] + k1; ++k)
      for (int j = box.lo[1]; j <= box.hi[1]; ++j)
        for (int i = box.lo[0]; i <= box.hi[0]; ++i) {
          const std::size_t q = t1->index(i, j, static_cast<int>(k));
          if (!where[q]) continue;
          const Eigen::Vector3d ijk =
              to_work.topLeftCorner<3, 3>() * Eigen::Vector3d(i, j, static_cast<double>(k)) +
              to_work.topRightCorner<3, 1>();
          const double f = std::exp(volume::interpolate_voxel(fit.log_field, ijk));
          t1->voxels[q] = static_cast<float>(t1->voxels[q] / f);
        }
  });
}

// N4 inside `brain`, applied to its voxels. Returns the report.
BiasReport correct_bias(volume::Volume& t1, const Bits& brain, int threads) {
  const BiasFit fit = fit_bias(t1, brain);
  apply_bias(fit, brain, threads, &t1);
  return fit.report;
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

Mask dilate(const Mask& mask, double r_mm, int threads) {
  if (!(r_mm >= 0)) throw InvalidInputError("dilating a mask: the radius must be 0 mm or more");
  if (mask.inside.size() != mask.geometry.voxel_count())
    throw InvalidInputError("dilating a mask: one flag per voxel of its grid needed");
  Mask out;
  out.geometry = mask.geometry;
  out.inside = detail::dilate(mask.inside, grid_of(mask.geometry), r_mm, threads);
  return out;
}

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
    // Noisy background: threshold the smoothed image (the noise is 2.5x weaker there), and
    // the raw one too: the smoothing alone lets in a shell a voxel wide of noise and of the
    // partial-volume rim of a resampled image (measured on Colin27 moved with 1 % noise: 9.2 %
    // of the brain's volume outside the true mask; both thresholds: see docs/brainmask.md).
    const volume::Volume s = volume::smooth(t1);
    for (std::size_t q = 0; q < fg.size(); ++q)
      fg[q] = s.voxels[q] > background && t1.voxels[q] > background;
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

double width_to_length(const Mask& mask, double* width_mm, double* length_mm) {
  // Every 7th inside voxel is plenty for percentiles of a brain (about 200 000 samples).
  std::vector<double> x, y;
  const auto& n = mask.geometry.size;
  std::size_t seen = 0;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const std::size_t at = static_cast<std::size_t>(i) + static_cast<std::size_t>(n[0]) * (j + static_cast<std::size_t>(n[1]) * k);
        if (!mask.inside[at] || seen++ % 7 != 0) continue;
        const Eigen::Vector3d w = mask.geometry.to_world(Eigen::Vector3d(i, j, k));
        x.push_back(w.x());
        y.push_back(w.y());
      }
  if (x.size() < 2) return 0;
  const auto spread = [](std::vector<double>& v) {
    const auto at = [&v](double q) {
      auto it = v.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
      std::nth_element(v.begin(), it, v.end());
      return *it;
    };
    return at(0.99) - at(0.01);
  };
  const double w = spread(x), l = spread(y);
  if (width_mm != nullptr) *width_mm = w;
  if (length_mm != nullptr) *length_mm = l;
  return l > 0 ? w / l : 0;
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
  double width = 0, length = 0;
  const double ratio = width_to_length(b.mask, &width, &length);
  if (ratio < kMinWidthToLength) {
    std::snprintf(buf, sizeof buf,
                  "the brain found is %.0f mm wide (left-right) and %.0f mm long (front-back), a ratio of %.2f "
                  "where whole brains measure 0.7-0.9: one hemisphere or a crop, not both hemispheres",
                  width, length, ratio);
    return buf;
  }
  return b.contrast.problem;
}

BrainMask prepare_brain(volume::Volume& t1, const BrainMaskOptions& options, int threads,
                        volume::Volume* as_read_out, const MaskReady& on_mask) {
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
    if (on_mask) on_mask(std::make_shared<const volume::Volume>(t1), r);  // the image is left as it was given
    if (as_read_out) *as_read_out = t1;
    return r;
  }
  // A foreground larger than any brain (adult brains: 1000-1800 ml; heads from 3000 ml) is
  // probably a head: the template is then read on its own thread while the profile is measured.
  // Only the time depends on this guess.
  const bool may_strip = options.mask_file.empty() && options.skull_strip != SkullStrip::kNo;
  Mask fg;
  r.evidence = measure_head_evidence(t1, &fg, threads, [&](const Mask& found) {
    if (may_strip && (options.skull_strip == SkullStrip::kYes || found.volume_ml() > 2000))
      detail::the_template(options, threads);
  });
  // The contrast is judged before N4 smooths away a label map's steps.
  const auto as_read = std::make_shared<volume::Volume>(t1);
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
    const detail::Template& tpl = detail::the_template(options, threads).get();
    lap("template");
    const Bits prior = detail::register_prior(t1, fg.inside, tpl, threads, &r.registration);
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
      BiasFit first;
      run_jobs({[&] { first = fit_bias(t1, n4_mask, kPriorBiasSpacingMm); },
                [&] { zones = detail::prior_zones(t1.geometry, prior, 1); }},
               threads);
      apply_bias(first, zones.zone, threads, &for_refinement);  // the refinement reads only its zone
      lap("bias_correction_prior");
    } else {
      zones = detail::prior_zones(t1.geometry, prior, threads);
    }
    brain =
        detail::refine_prior(options.bias_correction ? for_refinement : t1, prior, zones, threads, &tissue);
    for_refinement = volume::Volume{};
    r.registration.dice_with_prior = dice(make_mask(t1.geometry, prior), make_mask(t1.geometry, brain));
    lap("refinement");
  }
  r.mask = make_mask(t1.geometry, std::move(brain));
  r.brain_ml = r.mask.volume_ml();
  if (on_mask) on_mask(as_read, r);  // may keep it
  // The contrast is judged on the image as read, so it runs beside N4, whose fit is
  // single-threaded (ITK's, one work unit): OASIS-02, the stage 1.56 -> 1.44-1.48 s.
  // Each job writes only its own report; N4 corrects inside the tissue a head keeps, or the
  // stripped brain.
  if (options.bias_correction) {
    const Bits& region = head ? tissue : r.mask.inside;
    run_jobs({[&] { r.bias = correct_bias(t1, region, threads); },
              [&] { r.contrast = assess_contrast(*as_read, r.mask, threads); }},
             threads);
    lap("bias_correction");
  } else {
    r.bias.skipped_because = "--no-bias-correction";
    r.contrast = assess_contrast(*as_read, r.mask, threads);
  }
  const auto& keep = tissue.empty() ? r.mask.inside : tissue;
  r.tissue_ml =
      static_cast<double>(std::count(keep.begin(), keep.end(), std::uint8_t{1})) * voxel_ml(t1.geometry);
  const float fill = std::min(0.0f, *std::min_element(t1.voxels.begin(), t1.voxels.end()));
  for (std::size_t q = 0; q < t1.voxels.size(); ++q)
    if (!keep[q]) t1.voxels[q] = fill;
  if (as_read_out) *as_read_out = as_read.use_count() == 1 ? std::move(*as_read) : *as_read;
  return r;
}

}  // namespace brainmatch::brainmask
