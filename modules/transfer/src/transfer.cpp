#include "brainmatch/transfer/transfer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <set>

#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/matching/nearest.h"
#include "brainmatch/mesh/adjacency.h"
#include "brainmatch/volume/resample.h"

namespace brainmatch::transfer {

namespace {

int label_at(const volume::Volume& v, const Eigen::Vector3d& world) {
  const Eigen::Vector3d ijk = v.geometry.to_voxel(world);
  const int i = static_cast<int>(std::lround(ijk[0])), j = static_cast<int>(std::lround(ijk[1])),
            k = static_cast<int>(std::lround(ijk[2]));
  const auto& s = v.geometry.size;
  if (i < 0 || j < 0 || k < 0 || i >= s[0] || j >= s[1] || k >= s[2]) return 0;
  return static_cast<int>(std::lround(v.voxels[v.index(i, j, k)]));
}

// Whether a voxel centre of `v` within `radius` mm of `world` carries a label; `reach` is
// the half extent, in voxel indices along each axis, of a ball of that radius
// (index_reach()).
bool labelled_within(const volume::Volume& v, const Eigen::Vector3d& world, double radius,
                     const Eigen::Vector3i& reach) {
  const Eigen::Vector3d c = v.geometry.to_voxel(world);
  const auto& s = v.geometry.size;
  std::array<int, 3> lo{}, hi{};
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(0, static_cast<int>(std::floor(c[a])) - reach[a]);
    hi[a] = std::min(s[a] - 1, static_cast<int>(std::ceil(c[a])) + reach[a]);
    if (lo[a] > hi[a]) return false;
  }
  const double r2 = radius * radius * (1 + 1e-12);
  for (int k = lo[2]; k <= hi[2]; ++k)
    for (int j = lo[1]; j <= hi[1]; ++j)
      for (int i = lo[0]; i <= hi[0]; ++i) {
        if (v.voxels[v.index(i, j, k)] == 0.0f) continue;
        if ((v.geometry.to_world(Eigen::Vector3d(i, j, k)) - world).squaredNorm() <= r2) return true;
      }
  return false;
}

// The half extents, in voxel indices, of a ball of `radius` mm on the grid: along axis a,
// radius times the norm of row a of the world-to-index matrix.
Eigen::Vector3i index_reach(const volume::VolumeGeometry& g, double radius) {
  const Eigen::Matrix3d to_index = g.voxel_to_ras.topLeftCorner<3, 3>().inverse();
  Eigen::Vector3i r;
  for (int a = 0; a < 3; ++a) r[a] = static_cast<int>(std::ceil(radius * to_index.row(a).norm()));
  return r;
}

}  // namespace

std::vector<int> sample_vertex_labels(const mesh::TriangleMesh& m,
                                      const std::vector<Eigen::Vector3d>& normals,
                                      const volume::Volume& labels, const RibbonSampling& s) {
  if (normals.size() != m.vertices.size())
    throw InvalidInputError("label sampling: one normal per vertex needed");
  if (!(s.step_mm > 0) || !(s.outer_mm >= s.inner_mm))
    throw InvalidInputError("label sampling: bad ribbon range");
  std::vector<int> out(m.vertices.size(), 0);
  std::map<int, int> votes;
  for (std::size_t v = 0; v < m.vertices.size(); ++v) {
    votes.clear();
    for (double d = s.inner_mm; d <= s.outer_mm + 1e-9; d += s.step_mm) {
      const int l = label_at(labels, m.vertices[v] + d * normals[v]);
      if (l != 0) ++votes[l];
    }
    int best = 0, count = 0;
    for (const auto& [l, c] : votes) {  // ascending labels: ties keep the smaller
      if (c > count) {
        best = l;
        count = c;
      }
    }
    out[v] = best;
  }
  return out;
}

std::vector<int> smooth_vertex_labels(const mesh::TriangleMesh& mesh, std::vector<int> labels, int passes) {
  if (labels.size() != mesh.vertices.size()) {
    throw InvalidInputError("label smoothing: one label per vertex is needed");
  }
  if (passes <= 0) return labels;
  return smooth_vertex_labels(mesh::build_adjacency(mesh), std::move(labels), passes);
}

std::vector<int> smooth_vertex_labels(const mesh::VertexAdjacency& adj, std::vector<int> labels, int passes) {
  if (adj.offsets.size() != labels.size() + 1)
    throw InvalidInputError("label smoothing: one label per vertex is needed");
  if (passes <= 0) return labels;
  std::vector<int> next(labels.size());
  std::vector<std::pair<int, int>> counts;  // (label, count), small
  for (int p = 0; p < passes; ++p) {
    for (int v = 0; v < static_cast<int>(labels.size()); ++v) {
      counts.assign(1, {labels[v], 1});
      for (int i = adj.begin(v); i < adj.end(v); ++i) {
        const int l = labels[adj.indices[i]];
        auto it = std::find_if(counts.begin(), counts.end(), [l](const auto& c) { return c.first == l; });
        if (it == counts.end()) {
          counts.emplace_back(l, 1);
        } else {
          ++it->second;
        }
      }
      int best = labels[v], most = counts.front().second;
      for (const auto& [l, c] : counts) {
        if (c > most || (c == most && l != labels[v] && best != labels[v] && l < best)) {
          best = l;
          most = c;
        }
      }
      next[v] = best;
    }
    std::swap(labels, next);
  }
  return labels;
}

std::vector<int> spread_voters(const std::vector<Eigen::Vector3d>& points, double spacing_mm) {
  std::vector<int> kept;
  if (!(spacing_mm > 0)) {
    kept.resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) kept[i] = static_cast<int>(i);
    return kept;
  }
  if (points.empty()) return kept;
  // A dense grid of cells over the points' box, each cell a linked list of the kept points in
  // it: a kept point closer than the spacing lies in the 27 cells around when a cell is at
  // least the spacing wide (wider when the box would need more than kMaxCells cells).
  constexpr double kMaxCells = 8e6;  // 32 MB of list heads; a brain at 1 mm needs about 3.3 M
  Eigen::Vector3d lo = points.front(), hi = points.front();
  for (const auto& p : points) {
    if (!p.allFinite()) throw InvalidInputError("spread voters: a point is not finite");
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d extent = hi - lo;
  double cell = spacing_mm;
  const auto cells_of = [&extent](double c) { return ((extent / c).array().floor() + 1).matrix().eval(); };
  while (cells_of(cell).prod() > kMaxCells) cell *= 1.5;
  const Eigen::Vector3d n = cells_of(cell);
  const long long nx = static_cast<long long>(n[0]), ny = static_cast<long long>(n[1]),
                  nz = static_cast<long long>(n[2]);
  std::vector<int> head(static_cast<std::size_t>(nx * ny * nz), -1), next(points.size(), -1);
  const double s2 = spacing_mm * spacing_mm;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& x = points[i];
    const Eigen::Vector3d f = (x - lo) / cell;
    const long long ci = std::min(nx - 1, static_cast<long long>(f[0])),
                    cj = std::min(ny - 1, static_cast<long long>(f[1])),
                    ck = std::min(nz - 1, static_cast<long long>(f[2]));
    bool near = false;
    for (long long c = std::max(0LL, ck - 1); c <= std::min(nz - 1, ck + 1) && !near; ++c)
      for (long long b = std::max(0LL, cj - 1); b <= std::min(ny - 1, cj + 1) && !near; ++b)
        for (long long a = std::max(0LL, ci - 1); a <= std::min(nx - 1, ci + 1) && !near; ++a)
          for (int j = head[static_cast<std::size_t>((c * ny + b) * nx + a)]; j >= 0; j = next[j])
            if ((points[j] - x).squaredNorm() < s2) {
              near = true;
              break;
            }
    if (near) continue;
    kept.push_back(static_cast<int>(i));
    int& h = head[static_cast<std::size_t>((ck * ny + cj) * nx + ci)];
    next[i] = h;
    h = static_cast<int>(i);
  }
  return kept;
}

VoteShortcut vote_shortcut(const mesh::TriangleMesh& atlas, const std::vector<int>& atlas_labels,
                           const std::vector<int>& atlas_sides, int neighbours, int threads,
                           double voter_spacing_mm) {
  const std::size_t n = atlas.vertices.size();
  if (atlas_labels.size() != n || (!atlas_sides.empty() && atlas_sides.size() != n))
    throw InvalidInputError("vote shortcut: one label (and side) per atlas vertex needed");
  if (neighbours < 1) throw InvalidInputError("vote shortcut: neighbours must be at least 1");
  for (int side : atlas_sides)
    if (side < -1 || side > 1) throw InvalidInputError("vote shortcut: a side is 0, 1 or -1 (neither)");
  VoteShortcut out;
  out.neighbours = neighbours;
  out.voter_spacing_mm = voter_spacing_mm > 0 ? voter_spacing_mm : 0;
  if (out.voter_spacing_mm > 0) out.voters = spread_voters(atlas.vertices, out.voter_spacing_mm);
  const std::vector<int> voters = out.voter_spacing_mm > 0 ? out.voters : spread_voters(atlas.vertices, 0);
  std::vector<double> reach(n, 0.0), gap(n, std::numeric_limits<double>::infinity());
  // reach: the k-th nearest distance of each vertex in every voter set that holds it (all
  // vertices; each side with the cut), the largest.
  const auto walk = [&](const std::vector<int>& set) {
    std::vector<Eigen::Vector3d> points;
    for (int j : set) points.push_back(atlas.vertices[j]);
    const matching::NearestPoints tree(points);
    const int k = std::min<int>(neighbours, static_cast<int>(points.size()));
    run_ranges(static_cast<long long>(set.size()), 32, threads, [&](long long s0, long long s1) {
      std::vector<unsigned> index(static_cast<std::size_t>(k));
      std::vector<double> d2(static_cast<std::size_t>(k));
      Eigen::Vector3d last = Eigen::Vector3d::Zero();
      double last_kth = -1;
      for (long long s = s0; s < s1; ++s) {
        const Eigen::Vector3d& x = points[s];
        const int found = tree.nearest_from(x, last, last_kth, k, index.data(), d2.data());
        last = x;
        last_kth = found == k ? d2[static_cast<std::size_t>(k - 1)] : -1;
        // Fewer points than `neighbours` in the set: the vote takes them all, however far.
        const double r = found == neighbours ? std::sqrt(d2[static_cast<std::size_t>(k - 1)])
                                             : std::numeric_limits<double>::infinity();
        const int j = set[s];
        reach[j] = std::max(reach[j], r);  // ranges of one set are disjoint; sets run one by one
      }
    });
  };
  // With sides, every vertex lies in a side's set, and all vertices hold that set: the k-th
  // distance among all of them is no larger, so the sides' walks alone give the same reach.
  if (atlas_sides.empty()) {
    walk(voters);
  } else {
    for (int side = 0; side < 2; ++side) {
      std::vector<int> set;
      for (int j : voters)
        if (atlas_sides[j] == side || atlas_sides[j] < 0) set.push_back(j);
      if (!set.empty()) walk(set);
    }
  }
  // gap: per label, a tree of its vertices and their bounding box; a vertex asks the trees of
  // the other labels whose box lies within the bound (the previous vertex's gap plus the step
  // between them, or that step alone when the previous vertex has another label).
  std::map<int, std::vector<int>> by_label;
  for (int j : voters) by_label[atlas_labels[j]].push_back(j);
  struct LabelTree {
    int label;
    std::vector<Eigen::Vector3d> points;
    Eigen::Vector3d lo, hi;
    std::unique_ptr<matching::NearestPoints> tree;
  };
  std::vector<LabelTree> trees;
  for (const auto& [label, members] : by_label) {
    LabelTree t;
    t.label = label;
    t.lo = t.hi = atlas.vertices[members.front()];
    for (int j : members) {
      t.points.push_back(atlas.vertices[j]);
      t.lo = t.lo.cwiseMin(atlas.vertices[j]);
      t.hi = t.hi.cwiseMax(atlas.vertices[j]);
    }
    trees.push_back(std::move(t));
  }
  for (auto& t : trees) t.tree = std::make_unique<matching::NearestPoints>(t.points);
  if (trees.size() > 1) {
    run_ranges(static_cast<long long>(voters.size()), 32, threads, [&](long long v0, long long v1) {
      double last_gap = -1;
      for (long long s = v0; s < v1; ++s) {
        const int j = voters[s];
        const Eigen::Vector3d& x = atlas.vertices[j];
        double bound = std::numeric_limits<double>::infinity();
        if (last_gap >= 0) {
          const int before = voters[s - 1];
          const double step = (x - atlas.vertices[before]).norm();
          bound = atlas_labels[before] == atlas_labels[j] ? last_gap + step : step;
          bound = bound * (1 + 1e-9) + 1e-12;
        }
        double best = std::numeric_limits<double>::infinity();
        for (int pass = 0; pass < 2 && !(best < std::numeric_limits<double>::infinity()); ++pass) {
          const double b2 = pass == 0 ? bound * bound : std::numeric_limits<double>::max();
          for (const auto& t : trees) {
            if (t.label == atlas_labels[j]) continue;
            const double box2 = (x - x.cwiseMax(t.lo).cwiseMin(t.hi)).squaredNorm();
            const double lim = std::min(b2, best * best);
            if (box2 >= lim) continue;
            unsigned idx = 0;
            double d2 = 0;
            if (t.tree->nearest(x, 1, &idx, &d2, lim) == 1) best = std::min(best, std::sqrt(d2));
          }
        }
        gap[j] = best;
        last_gap = best;
      }
    });
  }
  out.reach.assign(n, 0.0f);
  out.gap.assign(n, 0.0f);  // a vertex that does not vote: never certified
  for (int j : voters) {
    float r = static_cast<float>(reach[j]), g = static_cast<float>(gap[j]);
    if (static_cast<double>(r) < reach[j]) r = std::nextafter(r, std::numeric_limits<float>::infinity());
    if (static_cast<double>(g) > gap[j]) g = std::nextafter(g, 0.0f);
    out.reach[j] = r;
    out.gap[j] = g;
  }
  return out;
}

std::shared_ptr<const VoterTrees> voter_trees(const mesh::TriangleMesh& atlas, std::vector<int> voters,
                                              const std::vector<int>& atlas_sides) {
  if (!atlas_sides.empty() && atlas_sides.size() != atlas.vertices.size())
    throw InvalidInputError("label transfer: one hemisphere per atlas vertex needed");
  for (int j : voters)
    if (j < 0 || static_cast<std::size_t>(j) >= atlas.vertices.size())
      throw InvalidInputError("label transfer: a voter that is not an atlas vertex");
  auto t = std::make_shared<VoterTrees>();
  t->voters = std::move(voters);
  t->atlas_sides = atlas_sides;
  const auto build = [&](int s, const std::vector<int>& index) {
    std::vector<Eigen::Vector3d> points;  // the tree keeps its own copy
    points.reserve(index.size());
    for (int j : index) points.push_back(atlas.vertices[j]);
    if (!points.empty()) t->tree[s] = std::make_unique<matching::NearestPoints>(points);
  };
  if (atlas_sides.empty()) {
    t->index[2] = t->voters;
    build(2, t->index[2]);
  } else {
    for (int s = 0; s < 2; ++s) {
      for (int j : t->voters)
        if (atlas_sides[j] == s || atlas_sides[j] < 0) t->index[s].push_back(j);
      build(s, t->index[s]);
    }
  }
  return t;
}

LabelVotes surface_label_votes(const mesh::TriangleMesh& patient, const std::vector<int>& patient_concave,
                               const matching::DeformationGraph& map, const mesh::TriangleMesh& atlas,
                               const std::vector<int>& atlas_concave, const std::vector<int>& atlas_labels,
                               const SurfaceTransferOptions& o, const VertexSides* sides,
                               const VoteShortcut* shortcut) {
  if (patient_concave.size() != patient.vertices.size() || atlas_concave.size() != atlas.vertices.size() ||
      atlas_labels.size() != atlas.vertices.size()) {
    throw InvalidInputError("label transfer: per-vertex arrays do not match their surfaces");
  }
  if (sides != nullptr && (sides->patient.size() != patient.vertices.size() || sides->atlas.size() != atlas.vertices.size()))
    throw InvalidInputError("label transfer: one hemisphere per vertex of each surface needed");
  // With hemispheres: a tree of each side's atlas vertices (and those of neither, on the cut),
  // so that a patient vertex of a hemisphere is voted on by that hemisphere's atlas vertices
  // only, however far the map carried it; the tree of every voter, whatever its side, is built
  // only when some patient vertex needs it. The voters are all atlas vertices, or a spread
  // subset of them (o.voter_spacing_mm).
  const double spacing = o.voter_spacing_mm > 0 ? o.voter_spacing_mm : 0;
  const bool known = spacing > 0 && shortcut != nullptr && shortcut->voter_spacing_mm == spacing &&
                     !shortcut->voters.empty();
  const std::vector<int> voters = known ? shortcut->voters : spread_voters(atlas.vertices, spacing);
  const std::vector<int>& atlas_sides = sides != nullptr ? sides->atlas : std::vector<int>{};
  const bool given = shortcut != nullptr && shortcut->trees != nullptr && shortcut->trees->voters == voters &&
                     shortcut->trees->atlas_sides == atlas_sides;
  const std::shared_ptr<const VoterTrees> built =
      given ? shortcut->trees : voter_trees(atlas, voters, atlas_sides);
  const std::vector<int>* side_index[3] = {&built->index[0], &built->index[1], &built->index[2]};
  const matching::NearestPoints* side_tree[3] = {built->tree[0].get(), built->tree[1].get(),
                                                 built->tree[2].get()};
  const auto own_side = [&](std::size_t v) {
    const int side = sides != nullptr ? sides->patient[v] : -1;
    return side >= 0 && side_tree[side] != nullptr ? side : 2;
  };
  const std::size_t n = patient.vertices.size();
  std::unique_ptr<matching::NearestPoints> every;  // the tree of every voter, when some vertex needs it
  for (std::size_t v = 0; v < n && side_tree[2] == nullptr; ++v)
    if (own_side(v) == 2) {
      std::vector<Eigen::Vector3d> points;
      for (int j : voters) points.push_back(atlas.vertices[j]);
      every = std::make_unique<matching::NearestPoints>(points);
      side_tree[2] = every.get();
      side_index[2] = &voters;
    }
  LabelVotes out;
  out.best.assign(n, 0);
  // Each vertex's vote depends on that vertex alone: chunks of vertices on the threads, each
  // writing its own rows (gathered in chunk order below, so the layout does not depend on
  // the thread count).
  constexpr int kPieces = 32;
  std::vector<std::vector<std::pair<int, double>>> rows(kPieces);
  std::vector<std::vector<int>> counts(kPieces);
  std::vector<long long> first(kPieces + 1, 0);
  for (int c = 0; c <= kPieces; ++c) first[c] = static_cast<long long>(n) * c / kPieces;
  const int k = std::max(1, o.neighbours);
  const bool short_cut = shortcut != nullptr && shortcut->neighbours >= k && o.other_class_weight > 0 &&
                         shortcut->voter_spacing_mm == spacing &&
                         shortcut->reach.size() == atlas.vertices.size() &&
                         shortcut->gap.size() == atlas.vertices.size();
  run_jobs(
      [&] {
        std::vector<std::function<void()>> jobs;
        for (int c = 0; c < kPieces; ++c) {
          jobs.emplace_back([&, c] {
            std::vector<unsigned> index(static_cast<std::size_t>(k));
            std::vector<double> d2(static_cast<std::size_t>(k));
            std::vector<std::pair<int, double>> votes;  // (label, weight), ascending labels once sorted
            votes.reserve(static_cast<std::size_t>(k));
            counts[c].reserve(static_cast<std::size_t>(first[c + 1] - first[c]));
            // The previous vertex's k-th distance bounds this one's search (same neighbours).
            Eigen::Vector3d last_x = Eigen::Vector3d::Zero();
            int last_side = -2, last_found = 0;
            // The same for the shortcut's nearest voter.
            Eigen::Vector3d near_x = Eigen::Vector3d::Zero();
            int near_side = -2;
            double near_d2 = -1;
            for (long long v = first[c]; v < first[c + 1]; ++v) {
              const Eigen::Vector3d x = map.apply(patient.vertices[v]);
              votes.clear();
              const int side = own_side(static_cast<std::size_t>(v));
              if (short_cut) {
                unsigned i1 = 0;
                double e2 = 0;
                side_tree[side]->nearest_from(x, near_x, side == near_side ? near_d2 : -1, 1, &i1, &e2);
                near_x = x;
                near_side = side;
                near_d2 = e2;
                const int j = (*side_index[side])[i1];
                if (2 * std::sqrt(e2) + static_cast<double>(shortcut->reach[j]) <
                    static_cast<double>(shortcut->gap[j])) {
                  out.best[v] = atlas_labels[j];  // every voter has this label: share 1
                  counts[c].push_back(1);
                  rows[c].emplace_back(atlas_labels[j], 1.0);
                  continue;
                }
              }
              const double last_kth =
                  side == last_side && last_found == k ? d2[static_cast<std::size_t>(k - 1)] : -1;
              const int found =
                  side_tree[side]->nearest_from(x, last_x, last_kth, k, index.data(), d2.data());
              last_x = x;
              last_side = side;
              last_found = found;
              for (int i = 0; i < found; ++i) {
                const int j = (*side_index[side])[index[i]];
                const double w = (1.0 / (std::sqrt(d2[i]) + 0.5)) *
                                 (atlas_concave[j] == patient_concave[v] ? 1.0 : o.other_class_weight);
                const int label = atlas_labels[j];
                auto it = std::find_if(votes.begin(), votes.end(), [label](const auto& p) { return p.first == label; });
                if (it == votes.end()) {
                  votes.emplace_back(label, w);
                } else {
                  it->second += w;
                }
              }
              std::sort(votes.begin(), votes.end());
              int best = 0;
              double weight = -1, total = 0;
              for (const auto& [l, w] : votes) {
                total += w;
                if (w > weight) {
                  best = l;
                  weight = w;
                }
              }
              out.best[v] = best;
              counts[c].push_back(static_cast<int>(votes.size()));
              for (const auto& [l, w] : votes) rows[c].emplace_back(l, w / total);
            }
          });
        }
        return jobs;
      }(),
      o.threads);
  out.offsets.reserve(n + 1);
  out.offsets.push_back(0);
  for (int c = 0; c < kPieces; ++c) {
    for (int m : counts[c]) out.offsets.push_back(out.offsets.back() + m);
    for (const auto& [l, s] : rows[c]) {
      out.labels.push_back(l);
      out.shares.push_back(s);
    }
  }
  return out;
}

std::vector<int> transfer_surface_labels(const mesh::TriangleMesh& patient,
                                         const std::vector<int>& patient_concave,
                                         const matching::DeformationGraph& map,
                                         const mesh::TriangleMesh& atlas,
                                         const std::vector<int>& atlas_concave,
                                         const std::vector<int>& atlas_labels,
                                         const SurfaceTransferOptions& o) {
  auto votes = surface_label_votes(patient, patient_concave, map, atlas, atlas_concave, atlas_labels, o);
  if (o.diffusion_passes <= 0)
    return smooth_vertex_labels(patient, std::move(votes.best), o.smoothing_passes);
  const auto adjacency = mesh::build_adjacency(patient);
  return smooth_vertex_labels(adjacency,
                              diffuse_label_votes(adjacency, votes, o.diffusion_passes, o.threads).best,
                              o.smoothing_passes);
}

LabelVotes diffuse_label_votes(const mesh::VertexAdjacency& adj, const LabelVotes& votes, int passes,
                               int threads) {
  const std::size_t n = votes.best.size();
  if (votes.offsets.size() != n + 1 || adj.offsets.size() != n + 1 ||
      votes.labels.size() != static_cast<std::size_t>(votes.offsets.back()) ||
      votes.shares.size() != votes.labels.size())
    throw InvalidInputError("vote diffusion: the votes and the surface do not match");
  if (passes <= 0) return votes;
  LabelVotes cur = votes, next;
  constexpr int kPieces = 64;
  for (int pass = 0; pass < passes; ++pass) {
    // Fixed pieces, each writing its own rows, joined in order: the same bytes for any thread count.
    std::vector<std::vector<std::pair<int, double>>> rows(kPieces);
    std::vector<std::vector<int>> counts(kPieces);
    std::vector<std::function<void()>> jobs;
    for (int c = 0; c < kPieces; ++c) {
      jobs.push_back([&, c] {
        const std::size_t v0 = n * c / kPieces, v1 = n * (c + 1) / kPieces;
        std::vector<std::pair<int, double>> acc;  // (label, summed share), ascending labels
        for (std::size_t v = v0; v < v1; ++v) {
          acc.clear();
          const auto add = [&](int u) {
            for (int i = cur.offsets[u]; i < cur.offsets[u + 1]; ++i) {
              const int l = cur.labels[i];
              auto it = std::lower_bound(acc.begin(), acc.end(), l,
                                         [](const std::pair<int, double>& a, int b) { return a.first < b; });
              if (it == acc.end() || it->first != l) it = acc.insert(it, {l, 0.0});
              it->second += cur.shares[i];
            }
          };
          const int vi = static_cast<int>(v);
          add(vi);
          for (int i = adj.begin(vi); i < adj.end(vi); ++i) add(adj.indices[i]);
          const double ring = static_cast<double>(1 + adj.degree(vi));
          for (const auto& [l, x] : acc) rows[c].emplace_back(l, x / ring);
          counts[c].push_back(static_cast<int>(acc.size()));
        }
      });
    }
    run_jobs(jobs, threads);
    next.offsets.assign(1, 0);
    next.labels.clear();
    next.shares.clear();
    next.best.assign(n, 0);
    for (int c = 0; c < kPieces; ++c) {
      for (int m : counts[c]) next.offsets.push_back(next.offsets.back() + m);
      for (const auto& [l, x] : rows[c]) {
        next.labels.push_back(l);
        next.shares.push_back(x);
      }
    }
    std::swap(cur, next);
  }
  for (std::size_t v = 0; v < n; ++v) {
    double most = -1;
    for (int i = cur.offsets[v]; i < cur.offsets[v + 1]; ++i)  // ascending labels: ties keep the smaller
      if (cur.shares[i] > most) {
        most = cur.shares[i];
        cur.best[v] = cur.labels[i];
      }
  }
  return cur;
}

namespace {

// Visits the ribbon voxels of `t1` (see paint_ribbon) with their flat index, world position
// and nearest surface vertex, slab by slab on up to `threads` threads: `visit` is called
// concurrently for distinct voxels.
void for_each_ribbon_voxel(const volume::Volume& t1, const mesh::TriangleMesh& surface, const PaintOptions& o,
                           int threads,
                           const std::function<void(std::size_t, const Eigen::Vector3d&, int)>& visit) {
  const auto tree_ptr = o.surface_tree && o.surface_tree->holds(surface.vertices)
                            ? o.surface_tree
                            : std::make_shared<const matching::NearestPoints>(surface.vertices);
  const matching::NearestPoints& tree = *tree_ptr;
  const auto& s = t1.geometry.size;
  const double r2 = o.ribbon_mm * o.ribbon_mm;
  const Eigen::Vector3d sp = t1.geometry.spacing();
  const double pv = 0.5 * (sp[0] + sp[1] + sp[2]) / 3.0, pv2 = pv * pv;
  // Only a vertex within the ribbon's reach counts, and the previous voxel's nearest vertex
  // bounds this one's search too: the tree skips everything farther (the same vertices).
  // Above the white isovalue a voxel counts only within pv of a vertex: its search is bounded
  // by that (the same nearest vertex where it counts; the tree keeps the first of equals).
  const double reach = r2 * (1 + 1e-9), white_reach = std::min(r2, pv2) * (1 + 1e-9);
  const auto slab = [&](int k0, int k1) {
    Eigen::Vector3d last_x = Eigen::Vector3d::Zero();
    double last_d2 = -1;  // < 0: the previous voxel had no vertex within reach
    for (int k = k0; k < k1; ++k) {
      for (int j = 0; j < s[1]; ++j) {
        for (int i = 0; i < s[0]; ++i) {
          const std::size_t q = t1.index(i, j, k);
          const double value = t1.voxels[q];
          if (!(value >= o.ribbon_low)) continue;
          const Eigen::Vector3d x = t1.geometry.to_world(Eigen::Vector3d(i, j, k));
          unsigned v = 0;
          double d2 = 0;
          const bool white = value >= o.ribbon_high;
          const bool found =
              tree.nearest_from(x, last_x, last_d2, 1, &v, &d2, white ? white_reach : reach) == 1;
          last_x = x;
          last_d2 = found ? d2 : -1;
          if (!found || d2 > r2) continue;
          // Above the white isovalue only the voxels the white surface passes through.
          if (white && d2 > pv2) continue;
          visit(q, x, static_cast<int>(v));
        }
      }
    }
  };
  run_ranges(s[2], 16, threads,
             [&slab](long long k0, long long k1) { slab(static_cast<int>(k0), static_cast<int>(k1)); });
}

}  // namespace

volume::Volume paint_ribbon(const volume::Volume& t1, const mesh::TriangleMesh& patient,
                            const std::vector<int>& vertex_labels, const PaintOptions& o,
                            const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& map,
                            const volume::Volume* atlas_labels) {
  std::vector<AtlasView> gate;
  if (map && atlas_labels) gate.push_back({map, atlas_labels});
  return paint_ribbon(t1, patient, vertex_labels, o, gate);
}

RibbonVoxels find_ribbon_voxels(const volume::Volume& t1, const mesh::TriangleMesh& surface,
                                const PaintOptions& o) {
  RibbonVoxels r;
  r.grid = t1.geometry;
  r.surface_vertices = surface.vertices.size();
  r.low = o.ribbon_low;
  r.high = o.ribbon_high;
  r.mm = o.ribbon_mm;
  // One list per slice, joined in slice order: the same list for any thread count.
  const int slices = t1.geometry.size[2];
  std::vector<std::vector<std::pair<std::size_t, int>>> found(static_cast<std::size_t>(std::max(slices, 0)));
  const std::size_t per_slice = static_cast<std::size_t>(t1.geometry.size[0]) * t1.geometry.size[1];
  for_each_ribbon_voxel(t1, surface, o, o.threads, [&](std::size_t q, const Eigen::Vector3d&, int v) {
    found[q / per_slice].emplace_back(q, v);  // a slice is visited by one thread, in order
  });
  std::size_t n = 0;
  for (const auto& f : found) n += f.size();
  r.voxel.reserve(n);
  r.vertex.reserve(n);
  for (const auto& f : found)
    for (const auto& [q, v] : f) {
      r.voxel.push_back(q);
      r.vertex.push_back(v);
    }
  return r;
}

volume::Volume paint_ribbon(const volume::Volume& t1, const mesh::TriangleMesh& patient,
                            const std::vector<int>& vertex_labels, const PaintOptions& o,
                            const std::vector<AtlasView>& gate, const std::vector<float>* vertex_confidence,
                            volume::Volume* confidence) {
  if (vertex_labels.size() != patient.vertices.size())
    throw InvalidInputError("ribbon painting: one label per surface vertex needed");
  return paint_ribbon(find_ribbon_voxels(t1, patient, o), vertex_labels, o, gate, vertex_confidence,
                      confidence);
}

volume::Volume paint_ribbon(const RibbonVoxels& ribbon, const std::vector<int>& vertex_labels,
                            const PaintOptions& o, const std::vector<AtlasView>& gate,
                            const std::vector<float>* vertex_confidence, volume::Volume* confidence) {
  if (vertex_labels.size() != ribbon.surface_vertices)
    throw InvalidInputError("ribbon painting: one label per surface vertex needed");
  if (ribbon.low != o.ribbon_low || ribbon.high != o.ribbon_high || ribbon.mm != o.ribbon_mm ||
      ribbon.voxel.size() != ribbon.vertex.size())
    throw InvalidInputError("ribbon painting: the ribbon voxels were found with other options");
  if (confidence && (!vertex_confidence || vertex_confidence->size() != vertex_labels.size()))
    throw InvalidInputError("ribbon painting: one confidence per surface vertex needed");
  const volume::VolumeGeometry& g = ribbon.grid;
  volume::Volume out;
  out.geometry = g;
  out.voxels.assign(g.voxel_count(), 0.0f);
  if (confidence) {
    confidence->geometry = g;
    confidence->voxels.assign(g.voxel_count(), 0.0f);
  }
  const std::size_t nx = static_cast<std::size_t>(g.size[0]), nxy = nx * static_cast<std::size_t>(g.size[1]);
  const auto n = static_cast<long long>(ribbon.voxel.size());
  run_ranges(n, 16, o.threads, [&](long long r0, long long r1) {  // distinct voxels
    for (long long r = r0; r < r1; ++r) {
      const std::size_t q = ribbon.voxel[static_cast<std::size_t>(r)];
      const int v = ribbon.vertex[static_cast<std::size_t>(r)];
      if (vertex_labels[static_cast<std::size_t>(v)] == 0) continue;
      if (!gate.empty()) {
        const Eigen::Vector3d x = g.to_world(Eigen::Vector3d(
            static_cast<double>(q % nx), static_cast<double>((q % nxy) / nx), static_cast<double>(q / nxy)));
        double labelled = 0;
        for (const auto& a : gate) labelled += volume::labelled_fraction(*a.labels, a.map(x));
        if (labelled / static_cast<double>(gate.size()) < o.gate_threshold) continue;
      }
      out.voxels[q] = static_cast<float>(vertex_labels[static_cast<std::size_t>(v)]);
      if (confidence) confidence->voxels[q] = (*vertex_confidence)[static_cast<std::size_t>(v)];
    }
  });
  return out;
}

void paint_volume_labels(const volume::Volume& t1, const PaintOptions& o,
                         const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& map,
                         const volume::Volume& atlas_labels, const std::set<int>& volume_labels,
                         volume::Volume* dseg) {
  paint_volume_labels(t1, o, {{map, &atlas_labels}}, volume_labels, dseg);
}

void paint_volume_labels(const volume::Volume& t1, const PaintOptions& o,
                         const std::vector<AtlasView>& atlases, const std::set<int>& volume_labels,
                         volume::Volume* dseg, volume::Volume* confidence,
                         const std::vector<std::uint8_t>* region, bool atlas_extent,
                         const std::vector<TissueClass>* patient_tissue) {
  if (atlas_extent && !(o.volume_fill_mm >= 0 && std::isfinite(o.volume_fill_mm)))
    throw InvalidInputError("painting through the map: the fill distance must be 0 mm or more");
  if (dseg->voxels.size() != t1.voxels.size() ||
      (confidence && confidence->voxels.size() != t1.voxels.size()) ||
      (region && region->size() != t1.voxels.size()) ||
      (patient_tissue && patient_tissue->size() != t1.voxels.size()))
    throw InvalidInputError("painting through the map: the label map, the region and the T1 grids differ");
  if (volume_labels.empty() || atlases.empty()) return;
  const auto& s = t1.geometry.size;
  std::vector<Eigen::Vector3i> reach;
  for (const auto& a : atlases) reach.push_back(index_reach(a.labels->geometry, o.volume_fill_mm));
  const auto slab = [&](int k0, int k1) {
    std::vector<std::pair<int, int>> count;  // (label, atlases), few
    std::vector<Eigen::Vector3d> mapped(atlases.size());
    for (int k = k0; k < k1; ++k) {
      for (int j = 0; j < s[1]; ++j) {
        for (int i = 0; i < s[0]; ++i) {
          const std::size_t q = t1.index(i, j, k);
          if (region ? (*region)[q] == 0 : !(t1.voxels[q] >= o.ribbon_low)) continue;
          const Eigen::Vector3d x = t1.geometry.to_world(Eigen::Vector3d(i, j, k));
          count.clear();
          for (std::size_t a = 0; a < atlases.size(); ++a) {
            mapped[a] = atlases[a].map(x);
            const int l = label_at(*atlases[a].labels, mapped[a]);
            if (l == 0 || volume_labels.count(l) == 0) continue;
            auto it = std::find_if(count.begin(), count.end(), [l](const auto& c) { return c.first == l; });
            if (it == count.end()) {
              count.emplace_back(l, 1);
            } else {
              ++it->second;
            }
          }
          // The most frequent of the volume labels (ties: the smaller), painted when at least
          // half of the atlases carry it here.
          int best = 0, most = 0;
          for (const auto& [l, c] : count)
            if (c > most || (c == most && l < best)) {
              best = l;
              most = c;
            }
          if (best == 0 || 2 * most < static_cast<int>(atlases.size())) {
            if (!atlas_extent || dseg->voxels[q] == 0.0f) continue;
            // A volume atlas: the ribbon painting's label stays only where at least half of
            // the atlases label a voxel within volume_fill_mm of the image (the map's error).
            // An atlas whose tissue at map(x) is the patient's at x does not count.
            const TissueClass here = patient_tissue ? (*patient_tissue)[q] : kUnknown;
            int near = 0;
            for (std::size_t a = 0; a < atlases.size(); ++a) {
              if (here != kUnknown && atlases[a].tissue && atlases[a].tissue(mapped[a]) == here) continue;
              near += labelled_within(*atlases[a].labels, mapped[a], o.volume_fill_mm, reach[a]) ? 1 : 0;
            }
            if (2 * near < static_cast<int>(atlases.size())) {
              dseg->voxels[q] = 0.0f;
              if (confidence) confidence->voxels[q] = 0.0f;
            }
            continue;
          }
          dseg->voxels[q] = static_cast<float>(best);
          if (confidence) confidence->voxels[q] = static_cast<float>(most) / static_cast<float>(atlases.size());
        }
      }
    }
  };
  run_ranges(s[2], 16, o.threads,
             [&slab](long long k0, long long k1) { slab(static_cast<int>(k0), static_cast<int>(k1)); });
}

double ribbon_coverage(const volume::Volume& t1, const mesh::TriangleMesh& surface,
                       const volume::Volume& labels, const PaintOptions& o) {
  if (labels.voxels.size() != t1.voxels.size())
    throw InvalidInputError("ribbon coverage: labels and T1 grids differ");
  long long ribbon = 0, labelled = 0;
  for_each_ribbon_voxel(t1, surface, o, 1, [&](std::size_t q, const Eigen::Vector3d&, int) {
    ++ribbon;
    labelled += labels.voxels[q] != 0.0f ? 1 : 0;
  });
  return ribbon > 0 ? static_cast<double>(labelled) / static_cast<double>(ribbon) : 0.0;
}

std::vector<double> dice_per_label(const volume::Volume& a, const volume::Volume& b, int max_label) {
  if (a.voxels.size() != b.voxels.size())
    throw InvalidInputError("Dice: the two label maps have different grids");
  std::vector<long long> na(static_cast<std::size_t>(max_label) + 1, 0), nb(na), both(na);
  for (std::size_t q = 0; q < a.voxels.size(); ++q) {
    const long la = std::lround(a.voxels[q]), lb = std::lround(b.voxels[q]);
    if (la > 0 && la <= max_label) ++na[la];
    if (lb > 0 && lb <= max_label) ++nb[lb];
    if (la == lb && la > 0 && la <= max_label) ++both[la];
  }
  std::vector<double> d(static_cast<std::size_t>(max_label) + 1, std::numeric_limits<double>::quiet_NaN());
  for (int l = 1; l <= max_label; ++l) {
    if (na[l] + nb[l] > 0) d[l] = 2.0 * static_cast<double>(both[l]) / static_cast<double>(na[l] + nb[l]);
  }
  return d;
}

}  // namespace brainmatch::transfer
