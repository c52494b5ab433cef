// Marching cubes on a real volume with 1 and 2 threads (median of 9 runs each); checks the
// outputs are identical. Usage: bench_marching_cubes IMAGE [ISO]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "brainmatch/isosurface/marching_cubes.h"
#include "brainmatch/volume/io.h"
#include "brainmatch/volume/isovalue.h"
#include "brainmatch/volume/smooth.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_marching_cubes IMAGE [ISO]\n");
    return 2;
  }
  using namespace brainmatch;
  const auto original = volume::read_volume(argv[1]);
  const auto smoothed = volume::smooth(original);
  const double iso = argc > 2 ? std::atof(argv[2]) : volume::choose_isovalue(original, smoothed).iso;
  mesh::TriangleMesh reference;
  for (int threads : {1, 2}) {
    std::vector<double> times;
    mesh::TriangleMesh m;
    for (int r = 0; r < 9; ++r) {
      const auto t = std::chrono::steady_clock::now();
      m = isosurface::marching_cubes(smoothed, iso, threads);
      times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count());
    }
    std::sort(times.begin(), times.end());
    if (threads == 1) reference = m;
    const bool same = m.faces == reference.faces && m.vertices == reference.vertices;
    std::printf("marching cubes, %d thread(s): median %.4f s (min %.4f), %d vertices, %d faces%s\n", threads,
                times[4], times[0], m.vertex_count(), m.face_count(), same ? "" : "  OUTPUT DIFFERS");
  }
  return 0;
}
