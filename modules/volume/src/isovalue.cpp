#include "brainmatch/volume/isovalue.h"

#include <algorithm>
#include <cstdlib>
#include <cstdio>
#include <cmath>

#include "brainmatch/core/error.h"

namespace brainmatch::volume {

const char* surface_kind_name(SurfaceKind kind) { return kind == SurfaceKind::kPial ? "pial" : "white"; }

SurfaceKind surface_kind_from_name(const std::string& name) {
  if (name == "white") return SurfaceKind::kWhite;
  if (name == "pial") return SurfaceKind::kPial;
  throw InvalidInputError("surface '" + name + "': give white or pial");
}

void IsovalueOptions::validate() const {
  if (iso && !std::isfinite(*iso)) throw InvalidInputError("--iso must be a finite number");
  if (bins < 16) throw InvalidInputError("isovalue histogram needs at least 16 bins");
  if (!(csf_fraction_max > 0 && csf_fraction_max < 1)) {
    throw InvalidInputError("csf_fraction_max must lie in (0, 1)");
  }
  if (!(pial_fraction > 0 && pial_fraction < 1)) throw InvalidInputError("pial_fraction must lie in (0, 1)");
  if (!(tissue_floor >= 0 && tissue_floor < 1)) throw InvalidInputError("tissue_floor must lie in [0, 1)");
}

std::vector<int> otsu_split(const std::vector<double>& counts, const std::vector<double>& centres,
                            int classes) {
  const int n = static_cast<int>(counts.size());
  std::vector<double> p(n + 1, 0.0), s(n + 1, 0.0);  // prefix sums of count and count * centre
  for (int i = 0; i < n; ++i) {
    p[i + 1] = p[i] + counts[i];
    s[i + 1] = s[i] + counts[i] * centres[i];
  }
  auto term = [&](int a, int b) {  // S^2 / P of bins [a, b)
    const double pp = p[b] - p[a];
    const double ss = s[b] - s[a];
    return pp > 0 ? ss * ss / pp : -1.0;
  };
  double best = -1;
  std::vector<int> split;
  if (classes == 2) {
    for (int k = 1; k < n; ++k) {
      const double a = term(0, k), b = term(k, n);
      if (a < 0 || b < 0) continue;
      if (a + b > best) {
        best = a + b;
        split = {k};
      }
    }
  } else if (classes == 3) {
    for (int k1 = 1; k1 < n - 1; ++k1) {
      const double a = term(0, k1);
      if (a < 0) continue;
      for (int k2 = k1 + 1; k2 < n; ++k2) {
        const double b = term(k1, k2), c = term(k2, n);
        if (b < 0 || c < 0) continue;
        if (a + b + c > best) {
          best = a + b + c;
          split = {k1, k2};
        }
      }
    }
  } else {
    throw InvalidInputError("otsu_split: only 2 or 3 classes");
  }
  if (split.empty()) throw InvalidInputError("otsu_split: too few distinct intensities to split");
  return split;
}

void check_given_isovalue(const Volume& image, double iso) {
  if (image.voxels.empty()) return;
  // Below every voxel the "surface" is the image's box, at or above every voxel it is empty:
  // neither is a brain.
  const auto [lo, hi] = std::minmax_element(image.voxels.begin(), image.voxels.end());
  if (iso < *lo || iso >= *hi)
    throw InvalidInputError("--iso " + std::to_string(iso) + " lies outside the image's intensities (" +
                            std::to_string(*lo) + " .. " + std::to_string(*hi) +
                            "); give an isovalue between them, or leave --iso out for the automatic one");
}

IsovalueChoice choose_isovalue(const Volume& original, const Volume& smoothed,
                               const IsovalueOptions& options) {
  options.validate();
  const auto& g = original.geometry;
  const int nx = g.size[0], ny = g.size[1], nz = g.size[2];
  // Brain mask: original > 0, eroded once with the 6-neighbourhood.
  std::vector<float> values;
  values.reserve(original.voxels.size() / 2);
  for (int k = 1; k + 1 < nz; ++k) {
    for (int j = 1; j + 1 < ny; ++j) {
      for (int i = 1; i + 1 < nx; ++i) {
        const std::size_t q = original.index(i, j, k);
        const std::size_t sx = 1, sy = static_cast<std::size_t>(nx), sz = static_cast<std::size_t>(nx) * ny;
        const float* o = original.voxels.data();
        if (o[q] > 0 && o[q - sx] > 0 && o[q + sx] > 0 && o[q - sy] > 0 && o[q + sy] > 0 && o[q - sz] > 0 &&
            o[q + sz] > 0) {
          values.push_back(smoothed.voxels[q]);
        }
      }
    }
  }
  IsovalueChoice c;
  c.brain_voxels = static_cast<long long>(values.size());
  if (options.iso) {
    c.iso = *options.iso;
    c.method = "given with --iso";
  }
  if (values.size() < 1000) {
    if (options.iso) return c;
    throw InvalidInputError(
        "fewer than 1000 brain voxels (value > 0); cannot choose an isovalue automatically, pass --iso");
  }
  // Percentiles by linear interpolation between order statistics (as numpy).
  auto percentile = [&](double q) {
    const double pos = q / 100.0 * static_cast<double>(values.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    std::nth_element(values.begin(), values.begin() + static_cast<long>(lo), values.end());
    const double a = values[lo];
    if (lo + 1 >= values.size()) return a;
    const double b = *std::min_element(values.begin() + static_cast<long>(lo) + 1, values.end());
    return a + (pos - static_cast<double>(lo)) * (b - a);
  };
  const double lo = percentile(0.5);
  const double hi = percentile(99.5);
  const double floor = options.tissue_floor * percentile(90.0);
  if (!(hi > lo)) {
    if (options.iso) return c;
    throw InvalidInputError(
        "brain voxel intensities have no spread; cannot choose an isovalue automatically, pass --iso");
  }
  const int nb = options.bins;
  const double w = (hi - lo) / nb;
  std::vector<double> counts(nb, 0.0), centres(nb);
  for (int b = 0; b < nb; ++b) centres[b] = lo + (b + 0.5) * w;
  for (float v : values) {
    const int b = std::clamp(static_cast<int>(std::floor((v - lo) / w)), 0, nb - 1);
    counts[b] += 1;
  }
  const auto two = otsu_split(counts, centres, 2);
  const auto three = otsu_split(counts, centres, 3);
  c.otsu2 = lo + two[0] * w;
  c.otsu3 = {lo + three[0] * w, lo + three[1] * w};
  const double total = static_cast<double>(values.size());
  double n0 = 0, n1 = 0, s0 = 0, m0 = 0, m1 = 0;
  for (int b = 0; b < nb; ++b) {
    if (b < three[0]) {
      n0 += counts[b];
      m0 += counts[b] * centres[b];
    } else if (b < three[1]) {
      n1 += counts[b];
      m1 += counts[b] * centres[b];
    }
    if (b < two[0]) s0 += counts[b] * centres[b];
  }
  c.csf_mean = n0 > 0 ? m0 / n0 : lo;
  c.grey3_mean = n1 > 0 ? m1 / n1 : c.csf_mean;
  double grey_count = 0;
  for (int b = 0; b < two[0]; ++b) grey_count += counts[b];
  c.fractions3 = {n0 / total, n1 / total, (total - n0 - n1) / total};
  c.grey_mean = s0 / grey_count;
  // The grey/white split among the voxels above the tissue floor: the CSF, partial-volume
  // and background voxels below it (whose share depends on how far the mask reaches) do not
  // move it.
  std::vector<double> tissue = counts;
  for (int b = 0; b < nb; ++b)
    if (centres[b] < floor) tissue[b] = 0;
  c.tissue_floor = floor;
  const int tissue_split = otsu_split(tissue, centres, 2)[0];
  c.white = lo + tissue_split * w;
  double tn = 0, ts = 0;
  for (int b = 0; b < tissue_split; ++b) {
    tn += tissue[b];
    ts += tissue[b] * centres[b];
  }
  c.tissue_grey_mean = tn > 0 ? ts / tn : c.grey_mean;
  c.csf_class = c.fractions3[0] < options.csf_fraction_max;
  // The pial surface: the grey matter's outer edge, half-way from the grey mean (of the
  // tissue above the floor) to what lies beyond it: a CSF layer when the mask holds one (a CSF
  // class whose mean is under kCsfToGrey of the grey mean), else the zero beyond the mask.
  // Most brain masks leave little CSF: the 3-class split's lowest class is then the grey
  // matter's own partial-volume edge (mean 0.88-0.94 of the grey mean on five OASIS brains,
  // Colin27 and head phantoms), and its threshold put the pial surface inside the grey matter
  // of head phantoms (79 with a grey of 70: thickness 0.7-1.0 mm of 3).
  constexpr double kCsfToGrey = 0.7;
  c.csf_layer = c.csf_class && c.csf_mean < kCsfToGrey * c.tissue_grey_mean;
  c.pial = c.csf_layer ? 0.5 * (c.csf_mean + c.tissue_grey_mean) : options.pial_fraction * c.tissue_grey_mean;
  // The ribbon painting's floor keeps the value it was tuned with on the 20 OASIS pairs.
  c.ribbon_floor = 0.5 * (c.csf_class ? c.otsu3[0] : options.pial_fraction * c.grey_mean);
  if (!options.iso) {
    const bool white = options.surface == SurfaceKind::kWhite;
    c.iso = white ? c.white : c.pial;
    if (white) {
      c.method = "white: 2-class Otsu threshold of the brain voxels above the tissue floor";
    } else if (c.csf_layer) {
      c.method = "pial: half-way between the grey-matter and CSF means (a CSF layer in the mask)";
    } else {
      c.method = "pial: half the grey-matter mean (no CSF layer in the mask: its edge is the brain's)";
    }
  }
  return c;
}

}  // namespace brainmatch::volume
