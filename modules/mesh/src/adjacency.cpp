#include "brainmatch/mesh/adjacency.h"

#include <algorithm>

namespace brainmatch::mesh {

VertexAdjacency build_adjacency(const TriangleMesh& mesh) {
  const int n = mesh.vertex_count();
  VertexAdjacency a;
  a.offsets.assign(static_cast<std::size_t>(n) + 1, 0);
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k) a.offsets[f[k] + 1] += 2;
  for (int v = 0; v < n; ++v) a.offsets[v + 1] += a.offsets[v];
  std::vector<int> fill(a.offsets.begin(), a.offsets.end() - 1);
  a.indices.resize(static_cast<std::size_t>(a.offsets[n]));
  for (const auto& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      a.indices[fill[f[k]]++] = f[(k + 1) % 3];
      a.indices[fill[f[k]]++] = f[(k + 2) % 3];
    }
  }
  // Sort and deduplicate each ring in place, then compact.
  std::vector<int> offsets(static_cast<std::size_t>(n) + 1, 0);
  int out = 0;
  for (int v = 0; v < n; ++v) {
    auto b = a.indices.begin() + a.offsets[v], e = a.indices.begin() + a.offsets[v + 1];
    std::sort(b, e);
    e = std::unique(b, e);
    offsets[v] = out;
    for (auto it = b; it != e; ++it) a.indices[out++] = *it;
  }
  offsets[n] = out;
  a.indices.resize(static_cast<std::size_t>(out));
  a.offsets = std::move(offsets);
  return a;
}

}  // namespace brainmatch::mesh
