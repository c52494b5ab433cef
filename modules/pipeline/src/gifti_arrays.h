#pragma once
// GIFTI data arrays for per-vertex outputs (pipeline-internal).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "brainmatch/mesh/gifti.h"

namespace brainmatch::pipeline {

inline mesh::GiftiArray int_array(const std::vector<int>& values, const std::string& intent,
                                  const std::string& name) {
  mesh::GiftiArray a;
  a.intent = intent;
  a.is_float = false;
  a.rows = static_cast<int>(values.size());
  a.ints.assign(values.begin(), values.end());
  a.metadata["Name"] = name;
  return a;
}

inline mesh::GiftiArray float_array(const std::vector<double>& values, const std::string& name) {
  mesh::GiftiArray a;
  a.intent = "NIFTI_INTENT_SHAPE";
  a.rows = static_cast<int>(values.size());
  a.floats.reserve(values.size());
  for (double v : values) a.floats.push_back(static_cast<float>(v));
  a.metadata["Name"] = name;
  return a;
}

//! Records a robust display range in the array's metadata, DisplayRangeMin and DisplayRangeMax:
//! symmetric about 0, the 99th percentile of |value|, so that 1 % of the vertices lie outside
//! it. Discrete curvature on a marching-cubes surface has a few vertices of tiny area with
//! values a hundred times the rest (-486 to 905 per mm on an OASIS brain, 99.9th percentile
//! about 11): a viewer's min-max colour scale then shows nothing. The values themselves are
//! kept as computed.
inline void add_display_range(mesh::GiftiArray& a) {
  std::vector<float> mag;
  mag.reserve(a.floats.size());
  for (float v : a.floats)
    if (std::isfinite(v)) mag.push_back(std::fabs(v));
  if (mag.empty()) return;
  const auto nth = mag.begin() + static_cast<std::ptrdiff_t>(0.99 * static_cast<double>(mag.size() - 1));
  std::nth_element(mag.begin(), nth, mag.end());
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", -static_cast<double>(*nth));
  a.metadata["DisplayRangeMin"] = buf;
  std::snprintf(buf, sizeof buf, "%.6g", static_cast<double>(*nth));
  a.metadata["DisplayRangeMax"] = buf;
  a.metadata["DisplayRangeRule"] = "symmetric about 0: the 99th percentile of |value| (1 % of the vertices lie outside)";
}

}  // namespace brainmatch::pipeline
