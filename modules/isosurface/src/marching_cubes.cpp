#include "brainmatch/isosurface/marching_cubes.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "brainmatch/core/parallel.h"

namespace brainmatch::isosurface {

namespace {

// Cube corner c has offset (c & 1, (c >> 1) & 1, (c >> 2) & 1). Edge e = axis * 4 + combo
// runs along `axis` from the corner whose other two coordinates are the bits of `combo`
// (bit 0 for the lower-numbered other axis).
struct Edge {
  int axis;
  int from;  // corner with coordinate 0 along axis
  int to;
};

constexpr std::array<Edge, 12> make_edges() {
  std::array<Edge, 12> edges{};
  for (int axis = 0; axis < 3; ++axis) {
    const int lo = axis == 0 ? 1 : 0;
    const int hi = axis == 2 ? 1 : 2;
    for (int combo = 0; combo < 4; ++combo) {
      const int from = ((combo & 1) << lo) | (((combo >> 1) & 1) << hi);
      edges[axis * 4 + combo] = {axis, from, from | (1 << axis)};
    }
  }
  return edges;
}
constexpr std::array<Edge, 12> kEdges = make_edges();

int edge_between(int a, int b) {
  for (int e = 0; e < 12; ++e) {
    if ((kEdges[e].from == a && kEdges[e].to == b) || (kEdges[e].from == b && kEdges[e].to == a)) {
      return e;
    }
  }
  return -1;
}

// The triangle table, generated rather than typed in: for each of the 256 corner states,
// contour every cube face (each maximal run of inside corners along the face's boundary is
// cut off by one segment, which separates the inside corners of an ambiguous face), orient
// the segments as the boundary of the inside region, chain them into loops and fan each loop
// into triangles. Because a face's segments depend only on that face's corners, two cells
// sharing a face always agree, which makes the surface closed and manifold.
// True when two cube edges lie on a common cube face.
bool share_face(int e1, int e2) {
  const int c[4] = {kEdges[e1].from, kEdges[e1].to, kEdges[e2].from, kEdges[e2].to};
  for (int axis = 0; axis < 3; ++axis) {
    const int bit = (c[0] >> axis) & 1;
    bool same = true;
    for (int i = 1; i < 4; ++i) same = same && (((c[i] >> axis) & 1) == bit);
    if (same) return true;
  }
  return false;
}

// Vertex slots of a cell: 0-11 are the cell edges, 12 + c the centre of the c-th polygon
// that needs one.
constexpr int kCentreSlot = 12;

struct Table {
  std::array<std::vector<std::array<int, 3>>, 256> triangles;  // as vertex slots
  std::array<std::vector<std::vector<int>>, 256> centres;      // edges averaged per centre
  Table() {
    for (int state = 0; state < 256; ++state) {
      auto inside = [&](int c) { return ((state >> c) & 1) != 0; };
      std::array<int, 12> next;
      next.fill(-1);
      for (int axis = 0; axis < 3; ++axis) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        for (int side = 0; side < 2; ++side) {
          // Face corners, counter-clockwise seen from outside the cube.
          std::array<int, 4> ring;
          const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
          for (int i = 0; i < 4; ++i) {
            ring[i] = (side << axis) | (uv[i][0] << u) | (uv[i][1] << v);
          }
          if (side == 0) std::swap(ring[1], ring[3]);
          // Maximal runs of inside corners p_a..p_b; the segment goes from the exit edge
          // (p_b, p_b+1) to the entry edge (p_a-1, p_a), keeping the inside on the left.
          for (int a = 0; a < 4; ++a) {
            if (!inside(ring[a]) || inside(ring[(a + 3) % 4])) continue;  // a starts a run
            int b = a;
            while (inside(ring[(b + 1) % 4]) && (b + 1) % 4 != a) b = (b + 1) % 4;
            if ((b + 1) % 4 == a) break;  // all four inside: no crossing
            const int exit = edge_between(ring[b], ring[(b + 1) % 4]);
            const int entry = edge_between(ring[(a + 3) % 4], ring[a]);
            next[exit] = entry;
          }
        }
      }
      std::array<bool, 12> used{};
      for (int start = 0; start < 12; ++start) {
        if (next[start] < 0 || used[start]) continue;
        std::vector<int> loop;
        for (int e = start; !used[e]; e = next[e]) {
          used[e] = true;
          loop.push_back(e);
        }
        // The loop circles the inside corners; reversed, its normal points outwards.
        // Fan from an apex whose diagonals never join two vertices of one cube face: such a
        // diagonal (possible only across an ambiguous face) would also be an edge of the
        // neighbouring cell and make the surface non-manifold. If no apex qualifies, fan
        // from a vertex at the polygon's centre, which belongs to this cell alone.
        const int n = static_cast<int>(loop.size());
        int apex = -1;
        for (int a = 0; a < n && apex < 0; ++a) {
          bool ok = true;
          for (int d = 2; d + 1 < n && ok; ++d) ok = !share_face(loop[a], loop[(a + d) % n]);
          if (ok) apex = a;
        }
        if (apex >= 0) {
          for (int i = 1; i + 1 < n; ++i) {
            triangles[state].push_back({loop[apex], loop[(apex + i + 1) % n], loop[(apex + i) % n]});
          }
        } else {
          const int centre = kCentreSlot + static_cast<int>(centres[state].size());
          centres[state].push_back(loop);
          for (int i = 0; i < n; ++i) triangles[state].push_back({centre, loop[(i + 1) % n], loop[i]});
        }
      }
    }
  }
};

const Table& table() {
  static const Table t;
  return t;
}

}  // namespace

namespace {

// Marching cubes over the cell slabs [k_begin, k_end) of a volume, with its own vertex list.
// The vertices of the chunk's first and last corner planes are recorded by cell edge so that
// neighbouring chunks can be stitched together.
struct Chunk {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> faces;
  std::vector<int> bottom_x, bottom_y;  // ids on corner plane k_begin, per (i, j), or -1
  std::vector<int> top_x, top_y;        // ids on corner plane k_end
};

// For the column of corners (i, j), (i, j+1) in planes k and k+1: bit 0, 1, 2, 3. Spread
// to the cell-state bits of corner x = 0: (x, y, z) -> bit x + 2y + 4z.
constexpr std::array<int, 16> make_spread() {
  std::array<int, 16> t{};
  for (int c = 0; c < 16; ++c)
    t[c] = (c & 1) | ((c >> 1 & 1) << 2) | ((c >> 2 & 1) << 4) | ((c >> 3 & 1) << 6);
  return t;
}
constexpr std::array<int, 16> kSpread = make_spread();

void extract_chunk(const volume::Volume& volume, double iso, int k_begin, int k_end, Chunk& out) {
  const auto& g = volume.geometry;
  const int nx = g.size[0], ny = g.size[1];
  const Table& tab = table();
  const float fiso = static_cast<float>(iso);
  const std::size_t plane = static_cast<std::size_t>(nx) * ny;
  std::vector<std::uint8_t> in0(plane), in1(plane);
  // Vertex ids of the x and y edges of the lower (0) and upper (1) corner planes of the
  // current slab and of its z edges. Entries are never cleared: an id is current when it is
  // at least the first id made for that plane (see `valid`).
  std::vector<int> xe0(plane, -1), xe1(plane, -1), ye0(plane, -1), ye1(plane, -1), ze(plane, -1);
  auto fill_inside = [&](std::vector<std::uint8_t>& flags, int k) {
    const float* p = volume.voxels.data() + plane * static_cast<std::size_t>(k);
    for (std::size_t i = 0; i < plane; ++i) flags[i] = p[i] > fiso ? 1 : 0;
  };
  const bool flip = g.flips_handedness();
  constexpr double kMinT = 1e-3;
  auto make_vertex = [&](int i, int j, int k, int axis) {
    const int di = axis == 0, dj = axis == 1, dk = axis == 2;
    const double a = volume.at(i, j, k);
    const double b = volume.at(i + di, j + dj, k + dk);
    const double t = std::clamp((iso - a) / (b - a), kMinT, 1.0 - kMinT);
    out.vertices.push_back(g.to_world(Eigen::Vector3d(i + t * di, j + t * dj, k + t * dk)));
    return static_cast<int>(out.vertices.size()) - 1;
  };

  int lower_start = 0;  // first id made while the lower plane was current
  fill_inside(in0, k_begin);
  std::vector<int> column(static_cast<std::size_t>(nx));
  for (int k = k_begin; k < k_end; ++k) {
    fill_inside(in1, k + 1);
    const int upper_start = static_cast<int>(out.vertices.size());
    for (int j = 0; j + 1 < ny; ++j) {
      const std::size_t row = static_cast<std::size_t>(j) * nx;
      for (int i = 0; i < nx; ++i) {
        const std::size_t p = row + i;
        column[i] = in0[p] | (in0[p + nx] << 1) | (in1[p] << 2) | (in1[p + nx] << 3);
      }
      for (int i = 0; i + 1 < nx; ++i) {
        const int state = kSpread[column[i]] | (kSpread[column[i + 1]] << 1);
        if (state == 0 || state == 255) continue;
        int ids[16];
        for (int e = 0; e < 16; ++e) ids[e] = -2;
        auto edge_vertex = [&](int e) {
          if (ids[e] == -2) {
            const Edge& edge = kEdges[e];
            const int ox = edge.from & 1, oy = (edge.from >> 1) & 1, oz = (edge.from >> 2) & 1;
            const std::size_t q = static_cast<std::size_t>(j + oy) * nx + (i + ox);
            int* slot = nullptr;
            int first = upper_start;
            if (edge.axis == 0) {
              slot = oz ? &xe1[q] : &xe0[q];
              if (!oz) first = lower_start;
            } else if (edge.axis == 1) {
              slot = oz ? &ye1[q] : &ye0[q];
              if (!oz) first = lower_start;
            } else {
              slot = &ze[q];
            }
            if (*slot < first) *slot = make_vertex(i + ox, j + oy, k + oz, edge.axis);
            ids[e] = *slot;
          }
          return ids[e];
        };
        const auto& centres = tab.centres[state];
        for (std::size_t c = 0; c < centres.size(); ++c) {
          Eigen::Vector3d sum = Eigen::Vector3d::Zero();
          for (int e : centres[c]) sum += out.vertices[edge_vertex(e)];
          out.vertices.push_back(sum / static_cast<double>(centres[c].size()));
          ids[kCentreSlot + c] = static_cast<int>(out.vertices.size()) - 1;
        }
        for (const auto& tri : tab.triangles[state]) {
          int v[3];
          for (int c = 0; c < 3; ++c) v[c] = tri[c] < kCentreSlot ? edge_vertex(tri[c]) : ids[tri[c]];
          if (flip) std::swap(v[1], v[2]);
          out.faces.push_back({v[0], v[1], v[2]});
        }
      }
    }
    if (k == k_begin) {
      // The chunk's first corner plane, for stitching to the chunk below.
      out.bottom_x.resize(plane);
      out.bottom_y.resize(plane);
      for (std::size_t q = 0; q < plane; ++q) {
        out.bottom_x[q] = xe0[q] >= lower_start ? xe0[q] : -1;
        out.bottom_y[q] = ye0[q] >= lower_start ? ye0[q] : -1;
      }
    }
    std::swap(in0, in1);
    std::swap(xe0, xe1);
    std::swap(ye0, ye1);
    lower_start = upper_start;
  }
  out.top_x.resize(plane);
  out.top_y.resize(plane);
  for (std::size_t q = 0; q < plane; ++q) {
    out.top_x[q] = xe0[q] >= lower_start ? xe0[q] : -1;
    out.top_y[q] = ye0[q] >= lower_start ? ye0[q] : -1;
  }
}

// Fixed chunk height: the chunking, and so the output, does not depend on the thread count.
constexpr int kSlabsPerChunk = 16;

}  // namespace

mesh::TriangleMesh marching_cubes(const volume::Volume& volume, double iso, int threads) {
  const auto& g = volume.geometry;
  const int nx = g.size[0], ny = g.size[1], nz = g.size[2];
  mesh::TriangleMesh out;
  if (nx < 2 || ny < 2 || nz < 2) return out;
  table();  // build the table before the threads start
  const int chunks = (nz - 1 + kSlabsPerChunk - 1) / kSlabsPerChunk;
  std::vector<Chunk> parts(static_cast<std::size_t>(chunks));
  std::vector<std::function<void()>> jobs;
  for (int c = 0; c < chunks; ++c) {
    jobs.emplace_back([&, c] {
      extract_chunk(volume, iso, c * kSlabsPerChunk, std::min(nz - 1, (c + 1) * kSlabsPerChunk), parts[c]);
    });
  }
  run_jobs(jobs, threads);

  // Stitch: a chunk's first-plane vertices are the previous chunk's last-plane vertices.
  std::size_t nv = 0, nf = 0;
  for (const auto& p : parts) {
    nv += p.vertices.size();
    nf += p.faces.size();
  }
  out.vertices.reserve(nv);
  out.faces.reserve(nf);
  std::vector<int> remap;
  const std::vector<int>* below_top_x = nullptr;
  const std::vector<int>* below_top_y = nullptr;
  std::vector<int> below_remap;
  for (int c = 0; c < chunks; ++c) {
    const Chunk& p = parts[c];
    remap.assign(p.vertices.size(), -1);
    if (c > 0) {
      for (std::size_t q = 0; q < p.bottom_x.size(); ++q) {
        if (p.bottom_x[q] >= 0) remap[p.bottom_x[q]] = below_remap[(*below_top_x)[q]];
        if (p.bottom_y[q] >= 0) remap[p.bottom_y[q]] = below_remap[(*below_top_y)[q]];
      }
    }
    for (std::size_t v = 0; v < p.vertices.size(); ++v) {
      if (remap[v] >= 0) continue;
      remap[v] = static_cast<int>(out.vertices.size());
      out.vertices.push_back(p.vertices[v]);
    }
    for (const auto& f : p.faces) out.faces.push_back({remap[f[0]], remap[f[1]], remap[f[2]]});
    below_top_x = &p.top_x;
    below_top_y = &p.top_y;
    below_remap = remap;
  }
  return out;
}

}  // namespace brainmatch::isosurface
