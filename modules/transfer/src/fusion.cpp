// Multi-atlas fusion of per-vertex label votes.
#include "brainmatch/transfer/fusion.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "brainmatch/core/error.h"
#include "brainmatch/core/parallel.h"
#include "brainmatch/matching/nearest.h"
#include "brainmatch/mesh/adjacency.h"

namespace brainmatch::transfer {

std::vector<double> local_fit(const FitSurface& p, const matching::DeformationGraph& map, const FitSurface& a,
                              const FitOptions& o) {
  const std::size_t n = p.mesh.vertices.size();
  if (p.normals.size() != n || a.normals.size() != a.mesh.vertices.size())
    throw InvalidInputError("local fit: one normal per vertex needed");
  if (a.mesh.vertices.empty()) throw InvalidInputError("local fit: the atlas surface is empty");
  const matching::NearestPoints tree(a.mesh.vertices);
  std::vector<double> z(n, 0.0);
  run_ranges(static_cast<long long>(n), 32, o.threads, [&](long long v0, long long v1) {
    // The previous vertex's nearest distance bounds this one's search (the same answer).
    Eigen::Vector3d last_x = Eigen::Vector3d::Zero();
    double last_d2 = -1;
    for (long long v = v0; v < v1; ++v) {
      const Eigen::Vector3d x = map.apply(p.mesh.vertices[v]);
      unsigned j = 0;
      double d2 = 0;
      tree.nearest_from(x, last_x, last_d2, 1, &j, &d2);
      last_x = x;
      last_d2 = d2;
      const Eigen::Vector3d carried = map.apply(p.mesh.vertices[v] + p.normals[v]) - x;
      const double norm = carried.norm();
      const double along = norm > 0 ? carried.dot(a.normals[j]) / norm : 0.0;
      z[v] = o.normal_weight * along - o.distance_weight * std::sqrt(d2);
    }
  });
  // The patch: 1-ring means, each round reading the previous one's values only.
  const mesh::VertexAdjacency built = p.adjacency ? mesh::VertexAdjacency{} : mesh::build_adjacency(p.mesh);
  const mesh::VertexAdjacency& adj = p.adjacency ? *p.adjacency : built;
  std::vector<double> next(n);
  for (int r = 0; r < o.patch_passes; ++r) {
    for (std::size_t v = 0; v < n; ++v) {
      double sum = z[v];
      const int b = adj.begin(static_cast<int>(v)), e = adj.end(static_cast<int>(v));
      for (int i = b; i < e; ++i) sum += z[adj.indices[i]];
      next[v] = sum / static_cast<double>(1 + e - b);
    }
    std::swap(z, next);
  }
  for (double& w : z) w = std::exp(w);
  return z;
}

FusedLabels fuse_surface_labels(const mesh::TriangleMesh& patient,
                                const std::vector<const LabelVotes*>& votes,
                                const std::vector<std::vector<double>>& weights, const FusionOptions& o,
                                const mesh::VertexAdjacency* given_adjacency) {
  const std::size_t n = patient.vertices.size();
  if (votes.empty()) throw InvalidInputError("label fusion: no atlas given");
  if (!weights.empty() && weights.size() != votes.size())
    throw InvalidInputError("label fusion: one weight array per atlas needed");
  for (std::size_t k = 0; k < votes.size(); ++k) {
    if (votes[k]->best.size() != n || votes[k]->offsets.size() != n + 1)
      throw InvalidInputError("label fusion: an atlas's vote does not match the patient surface");
    if (!weights.empty() && !weights[k].empty() && weights[k].size() != n)
      throw InvalidInputError("label fusion: an atlas's weights do not match the patient surface");
  }
  const auto weight = [&weights](std::size_t k, std::size_t v) {
    return weights.empty() || weights[k].empty() ? 1.0 : weights[k][v];
  };
  // The fused vote of one vertex: per label, its weighted share (kWeighted) or its count
  // of atlas winners (kMajority, with the summed shares as the tie-break); `total` its sum.
  const auto tally = [&](std::size_t v, std::vector<std::pair<int, double>>* f, std::vector<double>* share,
                         double* total) {
    f->clear();
    share->clear();
    *total = 0;
    const auto add = [](std::vector<std::pair<int, double>>* to, int l, double x) {
      auto it = std::lower_bound(to->begin(), to->end(), std::make_pair(l, -1e300));
      if (it == to->end() || it->first != l) it = to->insert(it, {l, 0.0});
      it->second += x;
    };
    if (o.method == FusionMethod::kMajority) {
      std::vector<std::pair<int, double>> s;
      for (std::size_t k = 0; k < votes.size(); ++k) {
        add(f, votes[k]->best[v], 1.0);
        for (int i = votes[k]->offsets[v]; i < votes[k]->offsets[v + 1]; ++i)
          add(&s, votes[k]->labels[i], votes[k]->shares[i]);
      }
      *total = static_cast<double>(votes.size());
      for (const auto& [l, c] : *f) {
        const auto it = std::lower_bound(s.begin(), s.end(), std::make_pair(l, -1e300));
        share->push_back(it != s.end() && it->first == l ? it->second : 0.0);
      }
    } else {
      for (std::size_t k = 0; k < votes.size(); ++k) {
        const double w = weight(k, v);
        *total += w;
        for (int i = votes[k]->offsets[v]; i < votes[k]->offsets[v + 1]; ++i)
          add(f, votes[k]->labels[i], w * votes[k]->shares[i]);
      }
      share->assign(f->size(), 0.0);
    }
  };
  // One pass: each vertex's winner, and its fused vote (label, share of the total) kept for
  // the confidence of the label the smoothing leaves there.
  std::vector<int> winner(n, 0);
  std::vector<int> offsets(n + 1, 0);
  std::vector<std::pair<int, double>> fused;
  std::vector<std::pair<int, double>> f;
  std::vector<double> share;
  double total = 0;
  for (std::size_t v = 0; v < n; ++v) {
    tally(v, &f, &share, &total);
    double most = -1, tie = -1;
    for (std::size_t i = 0; i < f.size(); ++i) {  // ascending labels: full ties keep the smaller
      if (f[i].second > most || (f[i].second == most && share[i] > tie)) {
        winner[v] = f[i].first;
        most = f[i].second;
        tie = share[i];
      }
    }
    for (const auto& [l, x] : f) fused.emplace_back(l, total > 0 ? std::min(1.0, x / total) : 0.0);
    offsets[v + 1] = static_cast<int>(fused.size());
  }
  const bool diffuse = o.diffusion_passes > 0 && o.method == FusionMethod::kWeighted;
  if (given_adjacency != nullptr && given_adjacency->offsets.size() != n + 1)
    throw InvalidInputError("label fusion: the adjacency given does not match the patient surface");
  const bool smooth = o.smoothing_passes > 0;
  const mesh::VertexAdjacency built = (diffuse || smooth) && given_adjacency == nullptr
                                          ? mesh::build_adjacency(patient)
                                          : mesh::VertexAdjacency{};
  const mesh::VertexAdjacency& adjacency = given_adjacency != nullptr ? *given_adjacency : built;
  if (diffuse) {
    LabelVotes f_votes;
    f_votes.offsets = offsets;
    f_votes.best = winner;
    for (const auto& [l, x] : fused) {
      f_votes.labels.push_back(l);
      f_votes.shares.push_back(x);
    }
    winner = diffuse_label_votes(adjacency, f_votes, o.diffusion_passes, o.threads).best;
  }
  FusedLabels out;
  out.labels =
      smooth ? smooth_vertex_labels(adjacency, std::move(winner), o.smoothing_passes) : std::move(winner);
  out.confidence.assign(n, 0.0f);
  for (std::size_t v = 0; v < n; ++v) {
    const auto b = fused.begin() + offsets[v], e = fused.begin() + offsets[v + 1];
    const auto it = std::lower_bound(b, e, std::make_pair(out.labels[v], -1e300));
    if (it != e && it->first == out.labels[v]) out.confidence[v] = static_cast<float>(it->second);
  }
  return out;
}

}  // namespace brainmatch::transfer
