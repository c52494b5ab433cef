// Same-brain map accuracy (a benchmark, not a test): runs the single-atlas transfer of PATIENT
// with ATLAS and writes, for the patient's level-0 vertices and for every `stride`-th voxel of
// the patient's brain mask, the world point x, the global
// similarity's image pre(x) and the dense map's image map(x), as float32 triples after a
// header of int32 counts. scripts/bench-same-brain compares them with the known map that made
// the patient from the atlas brain.
//   bench_map_accuracy PATIENT ATLAS OUT.bin [STRIDE] [deformation.FIELD=VALUE ...]
// (FIELD: a DeformationOptions member below, to measure other settings)
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "brainmatch/pipeline/transfer_pipeline.h"

using namespace brainmatch;

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s PATIENT ATLAS OUT.bin [STRIDE]\n", argv[0]);
    return 2;
  }
  const int stride = argc > 4 ? std::stoi(argv[4]) : 2;
  pipeline::TransferOptions o;
  auto& d = o.deformation;
  const std::map<std::string, double*> fields = {{"node_spacing_mm", &d.node_spacing_mm},
                                                 {"rigidity_weight", &d.rigidity_weight},
                                                 {"smoothness_weight", &d.smoothness_weight},
                                                 {"landmark_weight", &d.landmark_weight},
                                                 {"dense_weight", &d.dense_weight},
                                                 {"reverse_weight", &d.reverse_weight},
                                                 {"huber_mm", &d.huber_mm},
                                                 {"min_normal_cos", &d.min_normal_cos},
                                                 {"max_pair_mm", &d.max_pair_mm},
                                                 {"function_tolerance", &d.function_tolerance},
                                                 {"ratio_spacing_mm", &d.ratio_spacing_mm},
                                                 {"ratio_smoothness", &d.ratio_smoothness},
                                                 {"intensity_weight", &d.intensity_weight}};
  for (int i = 5; i < argc; ++i) {
    const std::string a = argv[i];
    const auto eq = a.find('=');
    const std::string key = a.substr(0, eq), value = eq == std::string::npos ? "" : a.substr(eq + 1);
    if (key == "deformation.outer_iterations") {
      d.outer_iterations = std::stoi(value);
    } else if (key == "deformation.intensity_iterations") {
      d.intensity_iterations = std::stoi(value);
    } else if (key == "deformation.samples") {
      d.samples = std::stoi(value);
    } else if (key == "deformation.facing_candidates") {
      d.facing_candidates = std::stoi(value);
    } else if (key == "deformation.neighbours") {
      d.neighbours = std::stoi(value);
    } else if (key == "deformation.intensity_offset") {
      d.intensity_offset = std::stoi(value) != 0;
    } else if (key.rfind("deformation.", 0) == 0 && fields.count(key.substr(12))) {
      *fields.at(key.substr(12)) = std::stod(value);
    } else {
      std::fprintf(stderr, "unknown setting %s\n", a.c_str());
      return 2;
    }
  }
  o.segment.surface.refuse_unlabelable = true;
  o.segment.pictures = false;
  std::vector<pipeline::Atlas> atlases;
  const auto r = pipeline::run_transfer(argv[1], std::vector<std::filesystem::path>{argv[2]}, o, &atlases);
  const auto& map = r.atlases.front().map;
  const auto& mesh = r.patient.surface.hierarchy.levels.front().mesh;
  std::vector<float> out;
  const auto put = [&](const Eigen::Vector3d& x) {
    const Eigen::Vector3d p = map.pre().apply(x), m = map.apply(x);
    for (const auto& v : {x, p, m})
      for (int k = 0; k < 3; ++k) out.push_back(static_cast<float>(v[k]));
  };
  for (const auto& v : mesh.vertices) put(v);
  const int surface_points = static_cast<int>(mesh.vertices.size());
  const auto& mask = r.patient.surface.brain.mask;
  const auto& g = mask.geometry;
  for (int k = 0; k < g.size[2]; k += stride)
    for (int j = 0; j < g.size[1]; j += stride)
      for (int i = 0; i < g.size[0]; i += stride)
        if (mask.inside[i + static_cast<std::size_t>(g.size[0]) * (j + static_cast<std::size_t>(g.size[1]) * k)])
          put(g.to_world(Eigen::Vector3d(i, j, k)));
  const int voxel_points = static_cast<int>(out.size() / 9) - surface_points;
  std::ofstream f(argv[3], std::ios::binary);
  const int header[2] = {surface_points, voxel_points};
  f.write(reinterpret_cast<const char*>(header), sizeof header);
  f.write(reinterpret_cast<const char*>(out.data()), static_cast<std::streamsize>(out.size() * sizeof(float)));
  std::printf("surface points %d, brain voxels %d (stride %d); agreement %.3f\n", surface_points, voxel_points,
              stride, r.atlases.front().alignment_agreement);
  return f ? 0 : 1;
}
