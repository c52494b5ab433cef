#include "brainmatch/hierarchy/hierarchy.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "brainmatch/core/error.h"

namespace brainmatch::hierarchy {

namespace {

// An edge in the queue: its endpoints and their move stamps when it was queued. The entry
// is current while both endpoints are alive and neither has moved since.
struct Candidate {
  int u, w;
  unsigned su, sw;
};

// Edge-length priority queue with buckets on a logarithmic scale: 512 buckets per octave of
// squared length (edge lengths ordered to within 0.07 %), last in, first out within a
// bucket. Push and pop are O(1) and touch memory sequentially, several times faster than a
// binary heap of a million edges (measured on Colin27); the order is deterministic.
class LengthQueue {
 public:
  static constexpr int kPerOctave = 512;
  static constexpr int kMinOctave = -40;  // (1e-6 mm)^2
  static constexpr int kMaxOctave = 24;   // (4 m)^2
  LengthQueue() : buckets_((kMaxOctave - kMinOctave) * kPerOctave + 1) {}
  void push(double length2, const Candidate& c) {
    const double l = length2 > 0 ? std::log2(length2) : static_cast<double>(kMinOctave);
    const double pos =
        (std::clamp(l, static_cast<double>(kMinOctave), static_cast<double>(kMaxOctave)) - kMinOctave) *
        kPerOctave;
    const auto b = static_cast<std::size_t>(pos);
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
  //! The entry `ahead` pops after the next one in the current bucket, if there is one (for
  //! prefetching what its validity check will read).
  const Candidate* upcoming(std::size_t ahead) const {
    const auto& b = buckets_[cursor_];
    return b.size() > ahead ? &b[b.size() - 1 - ahead] : nullptr;
  }

 private:
  std::vector<std::vector<Candidate>> buckets_;
  std::size_t cursor_ = 0;
  std::size_t size_ = 0;
};

enum class Verdict { kOk, kTopology, kFlip, kDegenerate };

// Edge collapses on an indexed mesh with vertex-to-face lists. Faces keep their orientation
// (a collapse only renames v0 to v1 in them), so the surface stays consistently oriented.
class Collapser {
 public:
  Collapser(const mesh::TriangleMesh& input, const HierarchyOptions& options)
      : cos_max_(std::cos(options.max_normal_change_deg * M_PI / 180.0)),
        pos_(input.vertices),
        faces_(input.faces),
        face_alive_(input.faces.size(), 1),
        vertex_faces_(input.vertices.size()),
        alive_(input.vertices.size(), 1),
        stamp_(input.vertices.size(), 0),
        into_(input.vertices.size(), -1),
        blocked_(input.vertices.size()),
        maybe_blocked_(input.vertices.size(), 0) {
    const int nv = input.vertex_count();
    std::vector<int> valence(static_cast<std::size_t>(nv), 0);  // to size the face lists once
    for (int f = 0; f < input.face_count(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int v = faces_[f][k];
        if (v < 0 || v >= nv)
          throw TopologyError("hierarchy: face " + std::to_string(f) + " has an invalid vertex index");
        ++valence[v];
      }
    }
    for (int v = 0; v < nv; ++v) vertex_faces_[v].reserve(static_cast<std::size_t>(valence[v]));
    for (int f = 0; f < input.face_count(); ++f) {
      for (int k = 0; k < 3; ++k) vertex_faces_[faces_[f][k]].push_back(f);
    }
    check_closed_manifold();
    live_ = nv;
    for (int f = 0; f < input.face_count(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int u = faces_[f][k], w = faces_[f][(k + 1) % 3];
        if (u < w) push(u, w);  // each edge once: its two half-edges run in opposite directions
      }
    }
  }

  const HierarchyStats& stats() const { return stats_; }

  // Collapses edges until `target` vertices remain or no legal collapse is left.
  void run_to(int target) {
    while (live_ > target && !queue_.empty()) {
      const Candidate c = queue_.pop();
      // Nine in ten entries are stale (an endpoint moved or died since; Colin27: 3.4 M pops,
      // 0.38 M current): their check is a pair of random reads, fetched a few entries ahead
      // so that the cache misses overlap; so are the face lists and positions of an entry
      // about to be checked for a collapse. Prefetches only: the order is unchanged.
      if (const Candidate* next = queue_.upcoming(kPrefetchAhead)) {
        __builtin_prefetch(&stamp_[next->u]);
        __builtin_prefetch(&stamp_[next->w]);
        __builtin_prefetch(&vertex_faces_[next->u]);
        __builtin_prefetch(&vertex_faces_[next->w]);
      }
      if (const Candidate* next = queue_.upcoming(kCheckAhead)) {
        if (stamp_[next->u] == next->su && stamp_[next->w] == next->sw) {
          __builtin_prefetch(vertex_faces_[next->u].data());
          __builtin_prefetch(vertex_faces_[next->w].data());
          __builtin_prefetch(&pos_[next->u]);
          __builtin_prefetch(&pos_[next->w]);
        }
      }
      if (stamp_[c.u] != c.su || stamp_[c.w] != c.sw) continue;
      const Eigen::Vector3d mid = 0.5 * (pos_[c.u] + pos_[c.w]);
      const Verdict v = check(c.u, c.w, mid);
      if (v != Verdict::kOk) {
        if (v == Verdict::kTopology) ++stats_.rejected_topology;
        if (v == Verdict::kFlip) ++stats_.rejected_flip;
        if (v == Verdict::kDegenerate) ++stats_.rejected_degenerate;
        block(c.u, c.w);
        block(c.w, c.u);
        continue;
      }
      collapse(c.u, c.w, mid);
    }
  }

  HierarchyLevel snapshot(double fraction) {
    HierarchyLevel level;
    level.fraction = fraction;
    const int n = static_cast<int>(pos_.size());
    std::vector<int> compact(static_cast<std::size_t>(n), -1);
    level.source_vertex.reserve(static_cast<std::size_t>(live_));
    level.mesh.vertices.reserve(static_cast<std::size_t>(live_));
    for (int v = 0; v < n; ++v) {
      if (!alive_[v]) continue;
      compact[v] = static_cast<int>(level.source_vertex.size());
      level.source_vertex.push_back(v);
      level.mesh.vertices.push_back(pos_[v]);
    }
    level.mesh.faces.reserve(static_cast<std::size_t>(
        std::count(face_alive_.begin(), face_alive_.end(), static_cast<unsigned char>(1))));
    for (std::size_t f = 0; f < faces_.size(); ++f) {
      if (!face_alive_[f]) continue;
      const auto& t = faces_[f];
      level.mesh.faces.push_back({compact[t[0]], compact[t[1]], compact[t[2]]});
    }
    level.ancestor.resize(static_cast<std::size_t>(n));
    for (int v = 0; v < n; ++v) level.ancestor[v] = compact[resolve(v)];
    return level;
  }

 private:
  void push(int u, int w) { queue_.push((pos_[u] - pos_[w]).squaredNorm(), {u, w, stamp_[u], stamp_[w]}); }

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

  // The vertex following v in face f (counter-clockwise).
  int next_in_face(int f, int v) const {
    const auto& t = faces_[f];
    return t[0] == v ? t[1] : (t[1] == v ? t[2] : t[0]);
  }

  // Neighbours of v (the vertex after v in each of its faces; on a closed manifold these
  // are all neighbours, each once).
  void neighbours(int v, std::vector<int>& out) const {
    out.clear();
    for (int f : vertex_faces_[v]) out.push_back(next_in_face(f, v));
  }

  void check_closed_manifold() {
    std::vector<int> out, back, a, b;
    for (int v = 0; v < static_cast<int>(pos_.size()); ++v) {
      const auto& fs = vertex_faces_[v];
      if (fs.empty())
        throw TopologyError("hierarchy: vertex " + std::to_string(v) +
                            " has no face; the input must be a closed 2-manifold");
      // Around a manifold vertex, "next" and "previous" vertices of its faces are the same
      // set, each once, and following next -> face -> next visits one single fan.
      out.clear();
      back.clear();
      for (int f : fs) {
        const int n = next_in_face(f, v);
        out.push_back(n);
        back.push_back(next_in_face(f, n));
      }
      a.assign(out.begin(), out.end());
      b.assign(back.begin(), back.end());
      std::sort(a.begin(), a.end());
      std::sort(b.begin(), b.end());
      if (std::adjacent_find(a.begin(), a.end()) != a.end() || a != b) {
        throw TopologyError(
            "hierarchy: the surface is open, non-manifold or inconsistently oriented at vertex " +
            std::to_string(v) + "; the input must be a closed, oriented 2-manifold");
      }
      // Single fan: walk from the first face through shared edges.
      std::size_t steps = 0;
      int cur = out[0];
      do {
        const auto it = std::find(back.begin(), back.end(), cur);  // face whose previous vertex is cur
        cur = out[static_cast<std::size_t>(it - back.begin())];
        ++steps;
      } while (cur != out[0] && steps <= out.size());
      if (steps != out.size()) {
        throw TopologyError(
            "hierarchy: vertex " + std::to_string(v) +
            " joins several sheets of surface (non-manifold vertex); the input must be a 2-manifold");
      }
    }
  }

  // Hoppe's consistency checks for collapsing edge (a, b) to position p.
  Verdict check(int a, int b, const Eigen::Vector3d& p) {
    // Link condition: the common neighbours of a and b are exactly the two vertices
    // opposite the edge; otherwise the collapse would pinch the surface or change its genus.
    neighbours(a, na_);
    neighbours(b, nb_);
    int common = 0;
    for (int x : na_) {
      if (std::find(nb_.begin(), nb_.end(), x) != nb_.end()) ++common;
    }
    if (common != 2) return Verdict::kTopology;
    if (na_.size() + nb_.size() < 7) return Verdict::kTopology;  // merged valence below 3
    for (int f : vertex_faces_[a]) {
      const auto& t = faces_[f];
      const bool has_b = t[0] == b || t[1] == b || t[2] == b;
      if (has_b) {
        // The vertex opposite the edge loses a neighbour; valence 3 would become 2.
        const int opp = t[0] != a && t[0] != b ? t[0] : (t[1] != a && t[1] != b ? t[1] : t[2]);
        if (vertex_faces_[opp].size() <= 3) return Verdict::kTopology;
      }
    }
    for (const int v : {a, b}) {
      for (int f : vertex_faces_[v]) {
        const auto& t = faces_[f];
        const bool has_a = t[0] == a || t[1] == a || t[2] == a;
        const bool has_b = t[0] == b || t[1] == b || t[2] == b;
        if (has_a && has_b) continue;  // removed by the collapse
        Eigen::Vector3d q[3], r[3];
        for (int k = 0; k < 3; ++k) {
          q[k] = pos_[t[k]];
          r[k] = t[k] == v ? p : q[k];
        }
        const Eigen::Vector3d before = (q[1] - q[0]).cross(q[2] - q[0]);
        const Eigen::Vector3d after = (r[1] - r[0]).cross(r[2] - r[0]);
        const double nb = before.norm(), na = after.norm();
        const double scale =
            std::max({(r[1] - r[0]).squaredNorm(), (r[2] - r[0]).squaredNorm(), (r[2] - r[1]).squaredNorm()});
        if (na <= 1e-10 * scale) return Verdict::kDegenerate;
        if (nb > 0 && before.dot(after) < cos_max_ * nb * na) return Verdict::kFlip;
      }
    }
    return Verdict::kOk;
  }

  // Remembers that edge (u, w) was rejected, once per endpoint, to retry it when the
  // neighbourhood changes.
  void block(int u, int w) {
    auto& b = blocked_[u];
    if (std::find(b.begin(), b.end(), w) == b.end()) b.push_back(w);
    maybe_blocked_[u] = 1;
  }

  void unblock(int u, int w) {
    auto& b = blocked_[u];
    const auto it = std::find(b.begin(), b.end(), w);
    if (it != b.end()) {
      *it = b.back();
      b.pop_back();
    }
  }

  void remove_face_from(int v, int f) {
    auto& fs = vertex_faces_[v];
    const auto it = std::find(fs.begin(), fs.end(), f);
    *it = fs.back();
    fs.pop_back();
  }

  // Collapses a into b (b survives, moved to p).
  void collapse(int a, int b, const Eigen::Vector3d& p) {
    for (int f : vertex_faces_[a]) {
      auto& t = faces_[f];
      if (t[0] == b || t[1] == b || t[2] == b) {
        face_alive_[f] = 0;
        for (int k = 0; k < 3; ++k) {
          if (t[k] != a) remove_face_from(t[k], f);
        }
      } else {
        for (int k = 0; k < 3; ++k) {
          if (t[k] == a) t[k] = b;
        }
        vertex_faces_[b].push_back(f);
      }
    }
    vertex_faces_[a].clear();
    vertex_faces_[a].shrink_to_fit();
    alive_[a] = 0;
    stamp_[a] = kDead;
    into_[a] = b;
    pos_[b] = p;
    ++stamp_[b];
    --live_;
    ++stats_.collapses;
    // New lengths around b; blocked edges one ring further may have become legal.
    neighbours(b, na_);
    for (int x : na_) push(b, x);
    for (const int v : {a, b}) {
      if (!maybe_blocked_[v]) continue;
      for (int y : blocked_[v]) unblock(y, v);
      blocked_[v].clear();
      maybe_blocked_[v] = 0;
    }
    for (int x : na_) {
      if (!maybe_blocked_[x]) continue;
      for (int y : blocked_[x]) {
        unblock(y, x);
        if (alive_[y]) push(x, y);
      }
      blocked_[x].clear();
      maybe_blocked_[x] = 0;
    }
  }

  static constexpr unsigned kDead = ~0u;  // stamp of a collapsed vertex: matches no queue entry
  static constexpr std::size_t kPrefetchAhead = 8;
  static constexpr std::size_t kCheckAhead = 2;
  double cos_max_;
  std::vector<Eigen::Vector3d> pos_;
  std::vector<std::array<int, 3>> faces_;
  std::vector<unsigned char> face_alive_;
  std::vector<std::vector<int>> vertex_faces_;
  std::vector<unsigned char> alive_;
  std::vector<unsigned> stamp_;
  std::vector<int> into_;
  std::vector<std::vector<int>> blocked_;
  std::vector<unsigned char> maybe_blocked_;  // 0: blocked_ of the vertex is empty (saves reading it)
  std::vector<int> na_, nb_;
  LengthQueue queue_;
  int live_ = 0;
  HierarchyStats stats_;
};

}  // namespace

void HierarchyOptions::validate() const {
  if (fractions.empty()) throw InvalidInputError("--levels needs at least one vertex fraction");
  for (std::size_t i = 0; i < fractions.size(); ++i) {
    // Below 0.1 % a brain's level has a few hundred vertices at most (and a small image's a
    // handful: --levels 100,1e-9 gave a 4-face level), too few to hold a sulcus.
    if (!(fractions[i] >= kMinLevelFraction && fractions[i] <= 1)) {
      throw InvalidInputError("--levels: every vertex percentage must lie in [0.1, 100] %");
    }
    if (i > 0 && !(fractions[i] < fractions[i - 1])) {
      throw InvalidInputError("--levels: vertex fractions must decrease from fine to coarse");
    }
  }
  if (!(max_normal_change_deg > 0 && max_normal_change_deg < 180)) {
    throw InvalidInputError("max_normal_change_deg must lie in (0, 180)");
  }
}

SurfaceHierarchy build_hierarchy(const mesh::TriangleMesh& input, const HierarchyOptions& options,
                                 const std::function<void(std::size_t, const HierarchyLevel&)>& on_level) {
  options.validate();
  Collapser collapser(input, options);
  SurfaceHierarchy h;
  h.levels.reserve(options.fractions.size());  // levels handed to on_level never move
  const int n = input.vertex_count();
  for (double fraction : options.fractions) {
    const int target = std::max(4, static_cast<int>(std::lround(fraction * n)));
    collapser.run_to(target);
    h.levels.push_back(collapser.snapshot(fraction));
    if (on_level) on_level(h.levels.size() - 1, h.levels.back());
  }
  h.stats = collapser.stats();
  return h;
}

}  // namespace brainmatch::hierarchy
