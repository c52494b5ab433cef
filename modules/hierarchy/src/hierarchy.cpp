#include "brainmatch/hierarchy/hierarchy.h"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <algorithm>
#include <cmath>


#include "brainmatch/core/error.h"

namespace brainmatch::hierarchy {

namespace {

struct Traits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  VertexAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge | OpenMesh::Attributes::Status);
};
// The one OpenMesh type of brainmatch; it stays inside this file.
using OMesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;

struct Candidate {
  int edge;
  unsigned stamp;
};

// Edge-length priority queue with buckets on a logarithmic scale: 512 buckets per octave of
// squared length (edge lengths ordered to within 0.07 %), last in, first out within a
// bucket. Push and pop are O(1) and touch memory sequentially, which makes it several
// times faster than a binary heap of a million edges; the order is deterministic.
class LengthQueue {
 public:
  static constexpr int kPerOctave = 512;
  static constexpr int kMinOctave = -40;  // (1e-6 mm)^2
  static constexpr int kMaxOctave = 24;   // (4 m)^2
  LengthQueue() : buckets_((kMaxOctave - kMinOctave) * kPerOctave + 1) {}
  void push(double length2, Candidate c) {
    const double l = length2 > 0 ? std::log2(length2) : static_cast<double>(kMinOctave);
    const double pos = (std::clamp(l, static_cast<double>(kMinOctave), static_cast<double>(kMaxOctave)) - kMinOctave) * kPerOctave;
    const std::size_t b = static_cast<std::size_t>(pos);
    buckets_[b].push_back(c);
    cursor_ = std::min(cursor_, b);
    ++size_;
  }
  bool empty() const { return size_ == 0; }
  Candidate pop() {
    while (buckets_[cursor_].empty()) ++cursor_;
    const Candidate c = buckets_[cursor_].back();
    buckets_[cursor_].pop_back();
    --size_;
    return c;
  }

 private:
  std::vector<std::vector<Candidate>> buckets_;
  std::size_t cursor_ = 0;
  std::size_t size_ = 0;
};

enum class Verdict { kOk, kTopology, kFlip, kDegenerate };

class Collapser {
 public:
  Collapser(const mesh::TriangleMesh& input, const HierarchyOptions& options)
      : cos_max_(std::cos(options.max_normal_change_deg * M_PI / 180.0)) {
    m_.reserve(input.vertices.size(), input.faces.size() * 3 / 2, input.faces.size());
    for (const auto& v : input.vertices) m_.add_vertex(OMesh::Point(v[0], v[1], v[2]));
    for (std::size_t f = 0; f < input.faces.size(); ++f) {
      const auto& t = input.faces[f];
      const auto fh = m_.add_face(m_.vertex_handle(static_cast<unsigned>(t[0])),
                                  m_.vertex_handle(static_cast<unsigned>(t[1])),
                                  m_.vertex_handle(static_cast<unsigned>(t[2])));
      if (!fh.is_valid()) {
        throw TopologyError("hierarchy: face " + std::to_string(f) +
                            " makes the surface non-manifold; the input must be a closed 2-manifold");
      }
    }
    for (const auto& vh : m_.vertices()) {
      if (m_.is_boundary(vh)) {
        throw TopologyError("hierarchy: the surface has a boundary at vertex " +
                            std::to_string(vh.idx()) + "; the input must be closed");
      }
    }
    live_ = static_cast<int>(m_.n_vertices());
    into_.assign(m_.n_vertices(), -1);
    stamp_.assign(m_.n_edges(), 0);
    blocked_.assign(m_.n_edges(), 0);
    for (const auto& eh : m_.edges()) push(eh);
  }

  int live() const { return live_; }
  const HierarchyStats& stats() const { return stats_; }

  // Collapses edges until `target` vertices remain or no legal collapse is left.
  void run_to(int target) {
    while (live_ > target && !heap_.empty()) {
      const Candidate c = heap_.pop();
      const OMesh::EdgeHandle eh(c.edge);
      if (m_.status(eh).deleted() || c.stamp != stamp_[c.edge]) continue;
      OMesh::HalfedgeHandle h = m_.halfedge_handle(eh, 0);
      const OMesh::Point mid = 0.5 * (m_.point(m_.from_vertex_handle(h)) + m_.point(m_.to_vertex_handle(h)));
      Verdict v = check(h, mid);
      if (v == Verdict::kTopology) {
        h = m_.halfedge_handle(eh, 1);
        v = check(h, mid);
      }
      if (v != Verdict::kOk) {
        if (v == Verdict::kTopology) ++stats_.rejected_topology;
        if (v == Verdict::kFlip) ++stats_.rejected_flip;
        if (v == Verdict::kDegenerate) ++stats_.rejected_degenerate;
        blocked_[c.edge] = 1;
        continue;
      }
      const auto v0 = m_.from_vertex_handle(h), v1 = m_.to_vertex_handle(h);
      m_.set_point(v1, mid);
      m_.collapse(h);
      into_[v0.idx()] = v1.idx();
      --live_;
      ++stats_.collapses;
      // New lengths around v1; blocked edges one ring further may have become legal.
      for (auto ve = m_.ve_iter(v1); ve.is_valid(); ++ve) push(*ve);
      for (auto vv = m_.vv_iter(v1); vv.is_valid(); ++vv) {
        for (auto ve = m_.ve_iter(*vv); ve.is_valid(); ++ve) {
          if (blocked_[ve->idx()] != 0) push(*ve);
        }
      }
    }
  }

  HierarchyLevel snapshot(double fraction) {
    HierarchyLevel level;
    level.fraction = fraction;
    const int n = static_cast<int>(m_.n_vertices());
    std::vector<int> compact(static_cast<std::size_t>(n), -1);
    for (int v = 0; v < n; ++v) {
      if (m_.status(OMesh::VertexHandle(v)).deleted()) continue;
      compact[v] = static_cast<int>(level.source_vertex.size());
      level.source_vertex.push_back(v);
      const auto& p = m_.point(OMesh::VertexHandle(v));
      level.mesh.vertices.emplace_back(p[0], p[1], p[2]);
    }
    for (const auto& fh : m_.faces()) {
      if (m_.status(fh).deleted()) continue;
      std::array<int, 3> f{};
      int k = 0;
      for (auto fv = m_.cfv_iter(fh); fv.is_valid(); ++fv) f[k++] = compact[fv->idx()];
      level.mesh.faces.push_back(f);
    }
    level.ancestor.resize(static_cast<std::size_t>(n));
    for (int v = 0; v < n; ++v) level.ancestor[v] = compact[resolve(v)];
    return level;
  }

 private:
  void push(OMesh::EdgeHandle eh) {
    const int e = eh.idx();
    blocked_[e] = 0;
    const auto h = m_.halfedge_handle(eh, 0);
    const double l2 = (m_.point(m_.to_vertex_handle(h)) - m_.point(m_.from_vertex_handle(h))).sqrnorm();
    heap_.push(l2, {e, ++stamp_[e]});
  }

  // Live representative of an input vertex, compressing the path.
  int resolve(int v) {
    int r = v;
    while (into_[r] >= 0) r = into_[r];
    while (into_[v] >= 0 && into_[v] != r) {
      const int next = into_[v];
      into_[v] = r;
      v = next;
    }
    return r;
  }

  // Hoppe's consistency checks for collapsing h (v0 -> v1) to position p.
  Verdict check(OMesh::HalfedgeHandle h, const OMesh::Point& p) {
    if (!m_.is_collapse_ok(h)) return Verdict::kTopology;
    const auto v0 = m_.from_vertex_handle(h), v1 = m_.to_vertex_handle(h);
    const auto f0 = m_.face_handle(h), f1 = m_.face_handle(m_.opposite_halfedge_handle(h));
    // Valence: the merged vertex keeps valence(v0) + valence(v1) - 4 neighbours; fewer than 3
    // would pinch the surface.
    if (static_cast<int>(m_.valence(v0) + m_.valence(v1)) - 4 < 3) return Verdict::kTopology;
    for (const auto vh : {v0, v1}) {
      for (auto vf = m_.cvf_iter(vh); vf.is_valid(); ++vf) {
        if (*vf == f0 || *vf == f1) continue;
        OMesh::Point q[3], r[3];
        int k = 0;
        for (auto fv = m_.cfv_iter(*vf); fv.is_valid(); ++fv, ++k) {
          q[k] = m_.point(*fv);
          r[k] = (*fv == v0 || *fv == v1) ? p : q[k];
        }
        const OMesh::Point before = (q[1] - q[0]) % (q[2] - q[0]);
        const OMesh::Point after = (r[1] - r[0]) % (r[2] - r[0]);
        const double nb = before.norm(), na = after.norm();
        const double scale = std::max({(r[1] - r[0]).sqrnorm(), (r[2] - r[0]).sqrnorm(), (r[2] - r[1]).sqrnorm()});
        if (na <= 1e-10 * scale) return Verdict::kDegenerate;
        if (nb > 0 && (before | after) < cos_max_ * nb * na) return Verdict::kFlip;
      }
    }
    return Verdict::kOk;
  }

  OMesh m_;
  double cos_max_;
  int live_ = 0;
  std::vector<int> into_;
  std::vector<unsigned> stamp_;
  std::vector<unsigned char> blocked_;
  LengthQueue heap_;
  HierarchyStats stats_;
};

}  // namespace

void HierarchyOptions::validate() const {
  if (fractions.empty()) throw InvalidInputError("--levels needs at least one vertex fraction");
  for (std::size_t i = 0; i < fractions.size(); ++i) {
    if (!(fractions[i] > 0 && fractions[i] <= 1)) {
      throw InvalidInputError("--levels: every vertex fraction must lie in (0, 100] %");
    }
    if (i > 0 && !(fractions[i] < fractions[i - 1])) {
      throw InvalidInputError("--levels: vertex fractions must decrease from fine to coarse");
    }
  }
  if (!(max_normal_change_deg > 0 && max_normal_change_deg < 180)) {
    throw InvalidInputError("max_normal_change_deg must lie in (0, 180)");
  }
}

SurfaceHierarchy build_hierarchy(const mesh::TriangleMesh& input, const HierarchyOptions& options) {
  options.validate();
  Collapser collapser(input, options);
  SurfaceHierarchy h;
  const int n = input.vertex_count();
  for (double fraction : options.fractions) {
    const int target = std::max(4, static_cast<int>(std::lround(fraction * n)));
    collapser.run_to(target);
    h.levels.push_back(collapser.snapshot(fraction));
  }
  h.stats = collapser.stats();
  return h;
}

}  // namespace brainmatch::hierarchy
