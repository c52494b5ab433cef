// The surface label vote's cost: the k nearest atlas vertices of every patient vertex (the
// vote's hot spot) for several k-d tree leaf sizes, checked to give the same neighbours, then
// the whole vote (transfer::surface_label_votes, one thread). CPU time of this thread, median
// of 5 runs each, so that a busy machine moves the figures less than wall time would.
// Usage: bench_vote PATIENT.surf.gii ATLAS.surf.gii [K]
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <vector>

#include "brainmatch/matching/deformation.h"
#include "brainmatch/matching/nearest.h"
#include "brainmatch/mesh/gifti.h"
#include "brainmatch/transfer/transfer.h"

namespace {

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double median_of(int runs, const std::function<void()>& f) {
  std::vector<double> s;
  for (int r = 0; r < runs; ++r) {
    const double t = cpu_seconds();
    f();
    s.push_back(cpu_seconds() - t);
  }
  std::sort(s.begin(), s.end());
  return s[s.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: bench_vote PATIENT.surf.gii ATLAS.surf.gii [K]\n");
    return 2;
  }
  using namespace brainmatch;
  const auto patient = mesh::gifti_to_surface(mesh::read_gifti(argv[1]), argv[1]);
  const auto atlas = mesh::gifti_to_surface(mesh::read_gifti(argv[2]), argv[2]);
  const int k = argc > 3 ? std::atoi(argv[3]) : 64;
  std::printf("patient %d vertices, atlas %d vertices, k = %d\n", patient.vertex_count(), atlas.vertex_count(), k);
  std::vector<unsigned> reference;
  for (int leaf : {10, 16, 32, 64}) {
    std::vector<unsigned> found(patient.vertices.size() * static_cast<std::size_t>(k));
    std::vector<double> d2(static_cast<std::size_t>(k));
    double build = 0;
    const double t = median_of(5, [&] {
      const double b = cpu_seconds();
      const matching::NearestPoints tree(atlas.vertices, leaf);
      build = cpu_seconds() - b;
      for (std::size_t v = 0; v < patient.vertices.size(); ++v)
        tree.nearest(patient.vertices[v], k, found.data() + v * k, d2.data());
    });
    if (reference.empty()) reference = found;
    std::printf("k-d tree leaf %2d: build + %d-NN queries %.3f s (build %.3f s)%s\n", leaf, k, t, build,
                found == reference ? "" : "  NEIGHBOURS DIFFER from leaf 10");
  }
  // The vote itself, with the identity map and made-up classes and labels (their values do not
  // change the work).
  std::vector<int> pc(patient.vertices.size()), ac(atlas.vertices.size()), labels(atlas.vertices.size());
  for (std::size_t v = 0; v < pc.size(); ++v) pc[v] = patient.vertices[v].z() > 0;
  for (std::size_t j = 0; j < ac.size(); ++j) {
    ac[j] = atlas.vertices[j].z() > 0;
    labels[j] = 1 + static_cast<int>(std::abs(std::floor(atlas.vertices[j].x() / 20)) * 8 +
                                      std::abs(std::floor(atlas.vertices[j].y() / 20)));
  }
  transfer::SurfaceTransferOptions o;
  o.neighbours = k;
  o.threads = 1;
  const matching::DeformationGraph identity;
  std::size_t rows = 0;
  const double vote = median_of(5, [&] {
    rows = transfer::surface_label_votes(patient, pc, identity, atlas, ac, labels, o).labels.size();
  });
  std::printf("surface_label_votes, 1 thread: %.3f s (%zu label rows)\n", vote, rows);
  return 0;
}
