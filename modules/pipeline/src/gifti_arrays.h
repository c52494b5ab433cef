#pragma once
// GIFTI data arrays for per-vertex outputs (pipeline-internal).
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

}  // namespace brainmatch::pipeline
