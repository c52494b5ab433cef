// Padding for an isosurface that would be open: tissue reaching the field of view's edge.
#include "brainmatch/volume/pad.h"

#include <cmath>

namespace brainmatch::volume {

bool touches_edge(const Volume& volume, double iso) {
  const auto s = volume.geometry.size;
  bool touches = false;
  for (int k = 0; k < s[2] && !touches; ++k)
    for (int j = 0; j < s[1] && !touches; ++j)
      for (int i = 0; i < s[0]; ++i) {
        const bool border = i == 0 || j == 0 || k == 0 || i == s[0] - 1 || j == s[1] - 1 || k == s[2] - 1;
        if (!border) {
          i = s[0] - 2;  // jump to the far face of this row
          continue;
        }
        if (volume.at(i, j, k) >= iso) {
          touches = true;
          break;
        }
      }
  return touches;
}

Volume padded_below(const Volume& volume, double iso) {
  const auto s = volume.geometry.size;
  Volume p;
  p.geometry = volume.geometry;
  p.geometry.size = {s[0] + 2, s[1] + 2, s[2] + 2};
  p.geometry.voxel_to_ras.topRightCorner<3, 1>() -=
      volume.geometry.voxel_to_ras.topLeftCorner<3, 3>() * Eigen::Vector3d::Ones();
  const float low = static_cast<float>(iso) - 1.0f - std::abs(static_cast<float>(iso));
  p.voxels.assign(p.geometry.voxel_count(), low);
  for (int k = 0; k < s[2]; ++k)
    for (int j = 0; j < s[1]; ++j)
      for (int i = 0; i < s[0]; ++i) p.at(i + 1, j + 1, k + 1) = volume.at(i, j, k);
  return p;
}

}  // namespace brainmatch::volume
