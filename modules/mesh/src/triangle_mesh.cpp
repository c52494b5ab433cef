#include "brainmatch/mesh/triangle_mesh.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <numeric>

namespace brainmatch::mesh {

namespace {

// Union-find with path halving.
struct DisjointSets {
  std::vector<int> parent;
  explicit DisjointSets(int n = 0) { reset(n); }
  // n singletons again, keeping the storage.
  void reset(int n) {
    parent.resize(static_cast<std::size_t>(n));
    std::iota(parent.begin(), parent.end(), 0);
  }
  int find(int x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// A half-edge: its undirected edge (smaller vertex index in the high 32 bits), its face and
// the vertex it leaves.
struct HalfEdgeKey {
  std::uint64_t key;
  int face, from;
};

}  // namespace

Eigen::Vector3d face_normal(const TriangleMesh& mesh, int face) {
  const auto& f = mesh.faces[face];
  const Eigen::Vector3d& a = mesh.vertices[f[0]];
  return (mesh.vertices[f[1]] - a).cross(mesh.vertices[f[2]] - a);
}

double surface_area(const TriangleMesh& mesh) {
  double area = 0;
  for (int f = 0; f < mesh.face_count(); ++f) area += 0.5 * face_normal(mesh, f).norm();
  return area;
}

double enclosed_volume(const TriangleMesh& mesh) {
  double v = 0;
  for (const auto& f : mesh.faces) {
    v += mesh.vertices[f[0]].dot(mesh.vertices[f[1]].cross(mesh.vertices[f[2]]));
  }
  return v / 6.0;
}

int count_flipped_faces(const TriangleMesh& before, const TriangleMesh& after, double max_angle_rad) {
  int flipped = 0;
  const double c = std::cos(max_angle_rad);
  for (int f = 0; f < before.face_count(); ++f) {
    const Eigen::Vector3d a = face_normal(before, f), b = face_normal(after, f);
    if (a.dot(b) < c * a.norm() * b.norm()) ++flipped;
  }
  return flipped;
}

EdgeCounts count_edges(const TriangleMesh& mesh) {
  // Each half-edge of a face without a repeated vertex is listed under its lower vertex by
  // its higher one; a run of equal entries in a vertex's sorted list is one edge, of as many
  // faces as the run is long.
  const std::size_t n = mesh.vertices.size();
  std::vector<int> start(n + 1, 0);
  const auto proper = [](const std::array<int, 3>& f) {
    return f[0] != f[1] && f[1] != f[2] && f[0] != f[2];
  };
  for (const auto& f : mesh.faces) {
    if (!proper(f)) continue;
    for (int k = 0; k < 3; ++k) ++start[static_cast<std::size_t>(std::min(f[k], f[(k + 1) % 3])) + 1];
  }
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<int> higher(static_cast<std::size_t>(start.back()));
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (const auto& f : mesh.faces) {
    if (!proper(f)) continue;
    for (int k = 0; k < 3; ++k) {
      const int a = f[k], b = f[(k + 1) % 3];
      higher[static_cast<std::size_t>(fill[static_cast<std::size_t>(std::min(a, b))]++)] = std::max(a, b);
    }
  }
  EdgeCounts c;
  for (std::size_t v = 0; v < n; ++v) {
    const auto b = higher.begin() + start[v], e = higher.begin() + start[v + 1];
    std::sort(b, e);
    for (auto i = b; i != e;) {
      auto j = i + 1;
      while (j != e && *j == *i) ++j;
      ++c.edges;
      if (j - i == 1) ++c.boundary_edges;
      i = j;
    }
  }
  return c;
}

Topology analyze_topology(const TriangleMesh& mesh) {
  Topology t;
  t.vertices = mesh.vertex_count();
  t.faces = mesh.face_count();
  // Sort half-edges by undirected edge (one 64-bit key, then the face) to count edges and
  // their incident faces.
  std::vector<HalfEdgeKey> half;
  half.reserve(mesh.faces.size() * 3);
  for (int f = 0; f < t.faces; ++f) {
    const auto& fv = mesh.faces[f];
    if (fv[0] == fv[1] || fv[1] == fv[2] || fv[0] == fv[2]) {
      ++t.degenerate_faces;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const int a = fv[k], b = fv[(k + 1) % 3];
      const auto lo = static_cast<std::uint32_t>(std::min(a, b)), hi = static_cast<std::uint32_t>(std::max(a, b));
      half.push_back({(static_cast<std::uint64_t>(lo) << 32) | hi, f, a});
    }
  }
  std::sort(half.begin(), half.end(), [](const HalfEdgeKey& a, const HalfEdgeKey& b) {
    return a.key != b.key ? a.key < b.key : a.face < b.face;
  });
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i + 1;
    while (j < half.size() && half[j].key == half[i].key) ++j;
    ++t.edges;
    const std::size_t n = j - i;
    if (n == 1) ++t.boundary_edges;
    if (n > 2) ++t.non_manifold_edges;
    if (n == 2 && half[i].from == half[i + 1].from) ++t.inconsistent_edges;
    i = j;
  }
  // Components through shared vertices; isolated vertices count as their own component.
  DisjointSets sets(t.vertices);
  for (const auto& f : mesh.faces) {
    sets.unite(f[0], f[1]);
    sets.unite(f[1], f[2]);
  }
  for (int v = 0; v < t.vertices; ++v) {
    if (sets.find(v) == v) ++t.components;
  }
  // Vertex manifoldness: the faces around a vertex must form a single fan, i.e. the
  // "opposite edges" (link) must be connected. Count link components per vertex. The links
  // are stored vertex by vertex in one array (offsets `start`).
  std::vector<int> start(static_cast<std::size_t>(t.vertices) + 1, 0);
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k) ++start[static_cast<std::size_t>(f[k]) + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<std::pair<int, int>> link(static_cast<std::size_t>(start.back()));
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k) link[static_cast<std::size_t>(fill[f[k]]++)] = {f[(k + 1) % 3], f[(k + 2) % 3]};
  std::vector<int> ids;
  DisjointSets ls;
  for (int v = 0; v < t.vertices; ++v) {
    const int b = start[v], e = start[v + 1];
    if (e - b < 2) continue;
    ids.clear();
    for (int i = b; i < e; ++i) {
      ids.push_back(link[i].first);
      ids.push_back(link[i].second);
    }
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    ls.reset(static_cast<int>(ids.size()));
    const auto id = [&ids](int x) {
      return static_cast<int>(std::lower_bound(ids.begin(), ids.end(), x) - ids.begin());
    };
    for (int i = b; i < e; ++i) ls.unite(id(link[i].first), id(link[i].second));
    int roots = 0;
    for (int i = 0; i < static_cast<int>(ids.size()); ++i) roots += ls.find(i) == i ? 1 : 0;
    if (roots > 1) ++t.non_manifold_vertices;
  }
  return t;
}

TriangleMesh keep_largest_component(const TriangleMesh& mesh, ComponentReport* report) {
  const int nv = mesh.vertex_count();
  DisjointSets sets(nv);
  for (const auto& f : mesh.faces) {
    sets.unite(f[0], f[1]);
    sets.unite(f[1], f[2]);
  }
  std::vector<int> faces_per_root(static_cast<std::size_t>(nv), 0);
  for (const auto& f : mesh.faces) ++faces_per_root[sets.find(f[0])];
  int components = 0;
  int best = -1;
  for (int v = 0; v < nv; ++v) {
    if (sets.find(v) != v) continue;
    if (faces_per_root[v] == 0) continue;  // isolated vertex, not a surface component
    ++components;
    // Roots are the smallest vertex index of their set, visited in increasing order: the
    // first maximum wins, which makes ties deterministic.
    if (best < 0 || faces_per_root[v] > faces_per_root[best]) best = v;
  }
  TriangleMesh out;
  std::vector<int> remap(static_cast<std::size_t>(nv), -1);
  if (best >= 0) {
    for (int v = 0; v < nv; ++v) {
      if (sets.find(v) == best) {
        remap[v] = out.vertex_count();
        out.vertices.push_back(mesh.vertices[v]);
      }
    }
    out.faces.reserve(static_cast<std::size_t>(faces_per_root[best]));
    for (const auto& f : mesh.faces) {
      if (remap[f[0]] >= 0) out.faces.push_back({remap[f[0]], remap[f[1]], remap[f[2]]});
    }
  }
  if (report != nullptr) {
    report->components = components;
    report->dropped_components = std::max(0, components - 1);
    report->dropped_faces = mesh.face_count() - out.face_count();
    report->dropped_vertices = nv - out.vertex_count();
  }
  return out;
}

std::vector<int> coarse_majority(const std::vector<int>& ancestor, const std::vector<int>& fine_labels,
                                 std::size_t coarse_vertices) {
  std::vector<std::map<int, int>> votes(coarse_vertices);
  for (std::size_t v = 0; v < ancestor.size() && v < fine_labels.size(); ++v) {
    const int u = ancestor[v];
    if (u >= 0 && static_cast<std::size_t>(u) < coarse_vertices) ++votes[static_cast<std::size_t>(u)][fine_labels[v]];
  }
  std::vector<int> out(coarse_vertices, 0);
  for (std::size_t u = 0; u < coarse_vertices; ++u) {
    int count = 0;
    for (const auto& [label, k] : votes[u])
      if (k > count) {
        out[u] = label;
        count = k;
      }
  }
  return out;
}

}  // namespace brainmatch::mesh
