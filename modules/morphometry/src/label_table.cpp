#include "brainmatch/morphometry/label_table.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace brainmatch::morphometry {

std::map<int, LabelMorphometry> label_morphometry(const std::vector<int>& labels, const std::vector<double>& area,
                                                  const std::vector<double>& thickness,
                                                  const std::vector<double>& mean_curvature,
                                                  const std::vector<double>& gaussian_curvature,
                                                  const std::vector<double>& depth) {
  const std::size_t n = labels.size();
  if (area.size() != n || thickness.size() != n || mean_curvature.size() != n || gaussian_curvature.size() != n ||
      depth.size() != n)
    throw std::invalid_argument("label_morphometry: the per-vertex arrays differ in length");
  struct Sums {
    double w = 0, t = 0, tt = 0, h = 0, k = 0, d = 0, dmax = 0, vol = 0;
    long long n = 0;
  };
  std::map<int, Sums> sums;
  for (std::size_t v = 0; v < n; ++v) {
    if (labels[v] <= 0) continue;
    Sums& s = sums[labels[v]];
    const double a = area[v];
    s.n += 1;
    s.w += a;
    s.t += a * thickness[v];
    // The grey volume of the vertex's column: Steiner's formula for a shell of thickness t
    // outside a surface of mean curvature H and Gaussian curvature K (exact on a sphere),
    // its factor held to [1/4, 4] against the few vertices of tiny area and huge curvature.
    const double t = thickness[v];
    const double factor = std::clamp(1.0 + mean_curvature[v] * t + gaussian_curvature[v] * t * t / 3.0, 0.25, 4.0);
    s.vol += a * t * (std::isfinite(factor) ? factor : 1.0);
    s.tt += a * thickness[v] * thickness[v];
    s.h += a * mean_curvature[v];
    s.k += a * gaussian_curvature[v];
    s.d += a * depth[v];
    s.dmax = std::max(s.dmax, depth[v]);
  }
  std::map<int, LabelMorphometry> out;
  for (const auto& [label, s] : sums) {
    LabelMorphometry m;
    m.vertices = s.n;
    m.area_mm2 = s.w;
    m.grey_volume_mm3 = s.vol;
    if (s.w > 0) {
      m.thickness_mean_mm = s.t / s.w;
      m.thickness_std_mm = std::sqrt(std::max(0.0, s.tt / s.w - m.thickness_mean_mm * m.thickness_mean_mm));
      m.mean_curvature = s.h / s.w;
      m.gaussian_curvature = s.k / s.w;
      m.depth_mean_mm = s.d / s.w;
    }
    m.depth_max_mm = s.dmax;
    out[label] = m;
  }
  return out;
}

}  // namespace brainmatch::morphometry
