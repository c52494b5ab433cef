// The split of a whole-brain surface into its two hemispheres, and the cortex mask from the
// transferred atlas labels.
#include <algorithm>
#include <cctype>
#include <map>
#include <numeric>
#include <utility>

#include "brainmatch/core/error.h"
#include "brainmatch/hemisphere/hemisphere.h"
#include "brainmatch/mesh/adjacency.h"

namespace brainmatch::hemisphere {

namespace {

constexpr int kDropped = -1, kLeft = 0, kRight = 1;

// Connected pieces of the vertices with the same side (>= 0), by the mesh's edges; pieces are
// numbered in the order of their lowest vertex.
std::vector<int> pieces(const mesh::VertexAdjacency& adj, const std::vector<int>& side, int* count) {
  const int n = static_cast<int>(side.size());
  std::vector<int> piece(n, -1), stack;
  int next = 0;
  for (int s = 0; s < n; ++s) {
    if (side[s] == kDropped || piece[s] >= 0) continue;
    piece[s] = next;
    stack.push_back(s);
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (int e = adj.begin(v); e < adj.end(v); ++e) {
        const int w = adj.indices[e];
        if (piece[w] < 0 && side[w] == side[v]) {
          piece[w] = next;
          stack.push_back(w);
        }
      }
    }
    ++next;
  }
  *count = next;
  return piece;
}

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void join(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// Removes, at every vertex where the faces of `faces` do not form one fan, the faces of all
// but its largest fan (ties: the fan with the lowest face), until every vertex has one fan.
void keep_one_fan_per_vertex(const mesh::TriangleMesh& mesh, std::vector<int>& faces) {
  // The whole mesh is a manifold: a vertex that kept all its faces has one fan. Only the
  // vertices that lost some (on the cut) are looked at.
  std::vector<int> all_faces(mesh.vertices.size(), 0);
  for (const auto& f : mesh.faces)
    for (int v : f) ++all_faces[static_cast<std::size_t>(v)];
  for (int round = 0; round < 20; ++round) {
    std::vector<int> kept_faces(mesh.vertices.size(), 0);
    for (int f : faces)
      for (int v : mesh.faces[static_cast<std::size_t>(f)]) ++kept_faces[static_cast<std::size_t>(v)];
    std::vector<int> slot(mesh.vertices.size(), -1);  // partial vertex -> its row in `incident`
    std::vector<std::vector<int>> incident;
    std::vector<int> partial;
    for (std::size_t v = 0; v < slot.size(); ++v)
      if (kept_faces[v] >= 2 && kept_faces[v] < all_faces[v]) {
        slot[v] = static_cast<int>(partial.size());
        partial.push_back(static_cast<int>(v));
      }
    incident.resize(partial.size());
    for (std::size_t i = 0; i < faces.size(); ++i)
      for (int v : mesh.faces[static_cast<std::size_t>(faces[i])])
        if (slot[static_cast<std::size_t>(v)] >= 0) incident[static_cast<std::size_t>(slot[v])].push_back(static_cast<int>(i));
    std::vector<char> remove(faces.size(), 0);
    bool any = false;
    for (std::size_t row = 0; row < partial.size(); ++row) {
      const std::size_t v = static_cast<std::size_t>(partial[row]);
      const auto& inc = incident[row];
      UnionFind fans(static_cast<int>(inc.size()));
      // Two faces around v are in one fan when they share an edge (v, w).
      std::map<int, int> by_other;  // w -> position in inc of a face with the edge (v, w)
      for (std::size_t a = 0; a < inc.size(); ++a)
        for (int w : mesh.faces[faces[inc[a]]]) {
          if (w == static_cast<int>(v)) continue;
          const auto it = by_other.find(w);
          if (it == by_other.end()) {
            by_other.emplace(w, static_cast<int>(a));
          } else {
            fans.join(it->second, static_cast<int>(a));
          }
        }
      std::map<int, int> size;
      for (std::size_t a = 0; a < inc.size(); ++a) ++size[fans.find(static_cast<int>(a))];
      if (size.size() < 2) continue;
      int keep = -1, keep_size = -1;
      for (const auto& [root, s] : size)  // roots ascend with the lowest member: ties go low
        if (s > keep_size) {
          keep = root;
          keep_size = s;
        }
      for (std::size_t a = 0; a < inc.size(); ++a)
        if (fans.find(static_cast<int>(a)) != keep) {
          remove[inc[a]] = 1;
          any = true;
        }
    }
    if (!any) return;
    std::vector<int> kept;
    for (std::size_t i = 0; i < faces.size(); ++i)
      if (!remove[i]) kept.push_back(faces[i]);
    faces.swap(kept);
  }
}

// The largest component of `faces` (through shared vertices; ties: the one with the lowest
// face), as a mesh with its vertices in their original order.
HemisphereSurface largest_piece(const mesh::TriangleMesh& mesh, const std::vector<int>& faces) {
  UnionFind uf(static_cast<int>(faces.size()));
  std::vector<int> first(mesh.vertices.size(), -1);
  for (std::size_t i = 0; i < faces.size(); ++i)
    for (int v : mesh.faces[faces[i]]) {
      if (first[v] < 0) {
        first[v] = static_cast<int>(i);
      } else {
        uf.join(first[v], static_cast<int>(i));
      }
    }
  std::map<int, int> size;
  for (std::size_t i = 0; i < faces.size(); ++i) ++size[uf.find(static_cast<int>(i))];
  int best = -1, best_size = 0;
  for (const auto& [root, s] : size)
    if (s > best_size) {
      best = root;
      best_size = s;
    }
  HemisphereSurface out;
  std::vector<char> used(mesh.vertices.size(), 0);
  for (std::size_t i = 0; i < faces.size(); ++i)
    if (uf.find(static_cast<int>(i)) == best)
      for (int v : mesh.faces[faces[i]]) used[v] = 1;
  std::vector<int> index(mesh.vertices.size(), -1);
  for (std::size_t v = 0; v < used.size(); ++v)
    if (used[v]) {
      index[v] = static_cast<int>(out.source_vertex.size());
      out.source_vertex.push_back(static_cast<int>(v));
      out.mesh.vertices.push_back(mesh.vertices[v]);
    }
  for (std::size_t i = 0; i < faces.size(); ++i)
    if (uf.find(static_cast<int>(i)) == best) {
      const auto& f = mesh.faces[faces[i]];
      out.mesh.faces.push_back({index[f[0]], index[f[1]], index[f[2]]});
    }
  return out;
}

// `given` when it is one of `mesh` (one row per vertex), else build_adjacency(mesh) in *built.
const mesh::VertexAdjacency& given_or_built(const mesh::TriangleMesh& mesh,
                                            const mesh::VertexAdjacency* given,
                                            mesh::VertexAdjacency* built) {
  if (given == nullptr) {
    *built = mesh::build_adjacency(mesh);
    return *built;
  }
  if (given->offsets.size() != mesh.vertices.size() + 1)
    throw InvalidInputError("hemisphere split: the adjacency given is not of this mesh");
  return *given;
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

HemisphereSplit split_hemispheres(const mesh::TriangleMesh& mesh, const Plane& plane,
                                  const std::vector<char>& keep, const mesh::VertexAdjacency* adjacency) {
  const int n = mesh.vertex_count();
  if (!keep.empty() && static_cast<int>(keep.size()) != n)
    throw InvalidInputError("hemisphere split: one keep flag per vertex needed");
  std::vector<int> side(n);
  for (int v = 0; v < n; ++v) {
    if (!keep.empty() && !keep[v]) {
      side[v] = kDropped;
    } else {
      side[v] = plane.signed_distance(mesh.vertices[v]) < 0 ? kLeft : kRight;
    }
  }
  return split_by_side(mesh, std::move(side), adjacency);
}

HemisphereSplit split_by_side(const mesh::TriangleMesh& mesh, std::vector<int> side,
                              const mesh::VertexAdjacency* adjacency) {
  const int n = mesh.vertex_count();
  if (static_cast<int>(side.size()) != n) throw InvalidInputError("hemisphere split: one side per vertex needed");
  for (int& s : side)
    if (s != kLeft && s != kRight) s = kDropped;
  mesh::VertexAdjacency built;
  const mesh::VertexAdjacency& adj = given_or_built(mesh, adjacency, &built);
  HemisphereSplit out;
  // Pieces of a side cut off from its largest piece go to the side they touch most.
  for (int round = 0; round < 3; ++round) {
    int count = 0;
    const std::vector<int> piece = pieces(adj, side, &count);
    std::vector<int> size(count, 0), piece_side(count, kDropped);
    for (int v = 0; v < n; ++v)
      if (piece[v] >= 0) {
        ++size[piece[v]];
        piece_side[piece[v]] = side[v];
      }
    int main[2] = {-1, -1};
    for (int p = 0; p < count; ++p) {
      const int s = piece_side[p];
      if (main[s] < 0 || size[p] > size[main[s]]) main[s] = p;
    }
    std::vector<std::array<long long, 2>> touches(count, {0, 0});
    for (int v = 0; v < n; ++v) {
      if (piece[v] < 0 || piece[v] == main[side[v]]) continue;
      for (int e = adj.begin(v); e < adj.end(v); ++e) {
        const int w = adj.indices[e];
        if (piece[w] >= 0 && piece[w] == main[side[w]] && side[w] != side[v]) ++touches[piece[v]][side[w]];
      }
    }
    bool changed = false;
    for (int v = 0; v < n; ++v) {
      const int p = piece[v];
      if (p < 0 || p == main[side[v]]) continue;
      const int other = 1 - side[v];
      if (touches[p][other] > 0) {
        side[v] = other;
        changed = true;
      }
    }
    if (!changed) break;
    for (int p = 0; p < count; ++p)
      if (p != main[piece_side[p]] && touches[p][1 - piece_side[p]] > 0) ++out.reassigned_components;
  }
  std::vector<int> faces[2];
  int kept_faces = 0;
  for (int f = 0; f < mesh.face_count(); ++f) {
    const auto& t = mesh.faces[f];
    if (side[t[0]] == kDropped || side[t[1]] == kDropped || side[t[2]] == kDropped) continue;
    ++kept_faces;
    if (side[t[0]] == side[t[1]] && side[t[1]] == side[t[2]]) faces[side[t[0]]].push_back(f);
  }
  for (int s : {kLeft, kRight}) keep_one_fan_per_vertex(mesh, faces[s]);
  out.left = largest_piece(mesh, faces[kLeft]);
  out.right = largest_piece(mesh, faces[kRight]);
  out.cut_faces = kept_faces - out.left.mesh.face_count() - out.right.mesh.face_count();
  out.dropped_vertices = n - static_cast<int>(out.left.source_vertex.size() + out.right.source_vertex.size());
  return out;
}

std::vector<int> vertex_sides(const HemisphereSplit& split, int vertex_count) {
  std::vector<int> side(static_cast<std::size_t>(vertex_count), kDropped);
  for (int v : split.left.source_vertex) side[static_cast<std::size_t>(v)] = kLeft;
  for (int v : split.right.source_vertex) side[static_cast<std::size_t>(v)] = kRight;
  return side;
}

bool is_non_cortical_name(const std::string& name) {
  const std::string s = lower(name);
  for (const char* key : {"cerebel", "vermis", "brainstem", "brain-stem", "brain_stem", "brain stem", "thalam", "caudate",
                          "putamen", "pallid", "amygdal", "accumbens"})
    if (s.find(key) != std::string::npos) return true;
  return false;
}

CortexMask cortex_mask(const mesh::TriangleMesh& mesh, const std::vector<int>& labels,
                       const std::vector<double>& vertex_area, const std::vector<std::string>& label_names,
                       const std::vector<int>& label_indices, double min_region_mm2,
                       const mesh::VertexAdjacency* adjacency) {
  const int n = mesh.vertex_count();
  if (static_cast<int>(labels.size()) != n || static_cast<int>(vertex_area.size()) != n ||
      label_names.size() != label_indices.size())
    throw InvalidInputError("cortex mask: one label and one area per vertex needed");
  std::map<int, bool> non_cortical;
  for (std::size_t i = 0; i < label_indices.size(); ++i)
    non_cortical[label_indices[i]] = is_non_cortical_name(label_names[i]);
  CortexMask out;
  double total = 0, labelled = 0;
  for (int v = 0; v < n; ++v) {
    total += vertex_area[v];
    if (labels[v] != 0) labelled += vertex_area[v];
  }
  out.labelled_area_share = total > 0 ? labelled / total : 0.0;
  out.unlabelled_dropped = out.labelled_area_share >= 0.5;
  std::vector<int> side(n);  // 0: non-cortical candidate, -1: cortex
  for (int v = 0; v < n; ++v) {
    const auto it = non_cortical.find(labels[v]);
    const bool named = it != non_cortical.end() && it->second;
    side[v] = named || (labels[v] == 0 && out.unlabelled_dropped) ? 0 : kDropped;
  }
  int count = 0;
  mesh::VertexAdjacency built;
  const std::vector<int> piece = pieces(given_or_built(mesh, adjacency, &built), side, &count);
  std::vector<double> area(count, 0.0);
  for (int v = 0; v < n; ++v)
    if (piece[v] >= 0) area[piece[v]] += vertex_area[v];
  out.keep.assign(n, 1);
  for (int v = 0; v < n; ++v)
    if (piece[v] >= 0 && area[piece[v]] >= min_region_mm2) {
      out.keep[v] = 0;
      out.dropped_area_mm2 += vertex_area[v];
    }
  return out;
}

}  // namespace brainmatch::hemisphere
