// Per-label statistics of a transferred labelling: volume, surface area, mean curvature.
#include <cmath>
#include <map>

#include "brainmatch/core/error.h"
#include "brainmatch/transfer/transfer.h"

namespace brainmatch::transfer {

std::map<int, LabelStatistics> label_statistics(const volume::Volume& labels,
                                                const std::vector<int>& vertex_labels,
                                                const std::vector<double>& vertex_area,
                                                const std::vector<double>& mean_curvature) {
  if (vertex_area.size() != vertex_labels.size() || mean_curvature.size() != vertex_labels.size())
    throw InvalidInputError("label_statistics: one area and one mean curvature per labelled vertex needed");
  std::map<int, LabelStatistics> out;
  const double voxel_mm3 = std::abs(labels.geometry.voxel_to_ras.topLeftCorner<3, 3>().determinant());
  std::map<int, long long> voxels;
  for (float v : labels.voxels)
    if (v != 0) ++voxels[static_cast<int>(std::lround(v))];
  for (const auto& [label, n] : voxels) out[label].volume_mm3 = static_cast<double>(n) * voxel_mm3;
  std::map<int, std::pair<double, double>> area;  // label -> (area, sum area * H)
  for (std::size_t v = 0; v < vertex_labels.size(); ++v) {
    auto& a = area[vertex_labels[v]];
    a.first += vertex_area[v];
    a.second += vertex_area[v] * mean_curvature[v];
  }
  for (const auto& [label, a] : area) {
    LabelStatistics& s = out[label];
    s.surface_area_mm2 = a.first;
    if (a.first > 0) s.mean_curvature_per_mm = a.second / a.first;
  }
  return out;
}

}  // namespace brainmatch::transfer
