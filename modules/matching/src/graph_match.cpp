#include "brainmatch/matching/graph_match.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "brainmatch/core/error.h"
#include "similarity_parameters.h"

namespace brainmatch::matching {

void MatchOptions::validate() const {
  if (!(distance_scale_mm > 0) || !(max_distance_mm > 0))
    throw InvalidInputError("matching: distance scales must be positive");
  if (!(unmatched_cost > 0)) throw InvalidInputError("matching: unmatched_cost must be positive");
  if (refit_rounds < 0 || refit_rounds > 50)
    throw InvalidInputError("matching: refit_rounds must lie in 0..50");
}

std::vector<int> solve_assignment(const std::vector<double>& cost, int n) {
  // Potentials u (rows), v (columns); p[j]: row assigned to column j (1-based, 0 = none).
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(static_cast<std::size_t>(n) + 1, 0), v(static_cast<std::size_t>(n) + 1, 0);
  std::vector<int> p(static_cast<std::size_t>(n) + 1, 0), way(static_cast<std::size_t>(n) + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(static_cast<std::size_t>(n) + 1, inf);
    std::vector<char> used(static_cast<std::size_t>(n) + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= n; ++j) {
        if (used[j]) continue;
        const double cur = cost[static_cast<std::size_t>(i0 - 1) * n + (j - 1)] - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      if (j1 == 0) throw SolverError("assignment: no finite assignment exists");
      for (int j = 0; j <= n; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> column(static_cast<std::size_t>(n), -1);
  for (int j = 1; j <= n; ++j) column[p[j] - 1] = j - 1;
  return column;
}

namespace {

struct CentroidCost {
  CentroidCost(const Eigen::Vector3d& p, const Eigen::Vector3d& q) : p_(p), q_(q) {}
  template <typename T>
  bool operator()(const T* const aa, const T* const log_scale, const T* const t, T* residual) const {
    similarity_difference(aa, log_scale, t, p_, q_, residual);
    return true;
  }
  Eigen::Vector3d p_, q_;
};

// Robust similarity fit of matched centroids, starting from `start`.
Similarity refit(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to,
                 const Similarity& start, double scale_mm) {
  SimilarityParameters params(start);
  ceres::Problem problem;
  for (std::size_t i = 0; i < from.size(); ++i) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<CentroidCost, 3, 3, 1, 3>(new CentroidCost(from[i], to[i])),
        new ceres::CauchyLoss(scale_mm), params.aa, &params.log_scale, params.t);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 50;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable())
    throw SolverError("matching: centroid re-fit failed: " + summary.BriefReport());
  return params.similarity();
}

}  // namespace

GraphMatch match_nodes(const std::vector<segmentation::SulcusNode>& patient,
                       const std::vector<segmentation::SulcusNode>& atlas, const Similarity& alignment,
                       const MatchOptions& o, const std::function<bool(int, int)>& allowed) {
  o.validate();
  const int np = static_cast<int>(patient.size()), na = static_cast<int>(atlas.size());
  GraphMatch out;
  out.transform = alignment;
  const double big = 1e9;  // forbidden pairs (an assignment always exists through the slots)
  for (int round = 0; round <= o.refit_rounds; ++round) {
    const int n = np + na;
    std::vector<double> cost(static_cast<std::size_t>(n) * n, big);
    std::vector<double> pair_cost(static_cast<std::size_t>(np) * na, big);
    for (int i = 0; i < np; ++i) {
      const Eigen::Vector3d x = out.transform.apply(patient[i].centroid);
      const Eigen::Vector3d nx = out.transform.apply_direction(patient[i].mean_normal);
      for (int j = 0; j < na; ++j) {
        const double d = (x - atlas[j].centroid).norm();
        if (d > o.max_distance_mm || (allowed && !allowed(patient[i].id, atlas[j].id))) continue;
        const double area = patient[i].area_mm2 > 0 && atlas[j].area_mm2 > 0
                                ? std::abs(std::log(out.transform.scale * out.transform.scale *
                                                    patient[i].area_mm2 / atlas[j].area_mm2))
                                : 0.0;
        const double c =
            (d / o.distance_scale_mm) * (d / o.distance_scale_mm) +
            o.normal_weight * (1.0 - nx.dot(atlas[j].mean_normal)) + o.area_weight * area +
            o.depth_weight * std::abs(patient[i].depth_mm - atlas[j].depth_mm) / o.distance_scale_mm;
        pair_cost[static_cast<std::size_t>(i) * na + j] = c;
        cost[static_cast<std::size_t>(i) * n + j] = c;
      }
      cost[static_cast<std::size_t>(i) * n + na + i] = o.unmatched_cost;  // patient i unmatched
    }
    for (int j = 0; j < na; ++j) {
      cost[static_cast<std::size_t>(np + j) * n + j] = o.unmatched_cost;  // atlas j unmatched
      for (int i = 0; i < np; ++i) cost[static_cast<std::size_t>(np + j) * n + na + i] = 0;
    }
    const std::vector<int> column = solve_assignment(cost, n);
    out.matches.clear();
    std::vector<Eigen::Vector3d> from, to;
    for (int i = 0; i < np; ++i) {
      const int j = column[i];
      if (j >= na || pair_cost[static_cast<std::size_t>(i) * na + j] >= big) continue;
      out.matches.push_back(
          {patient[i].id, atlas[j].id, pair_cost[static_cast<std::size_t>(i) * na + j], 0.0});
      from.push_back(patient[i].centroid);
      to.push_back(atlas[j].centroid);
    }
    if (round == o.refit_rounds || from.size() < 4) break;
    out.transform = refit(from, to, out.transform, o.distance_scale_mm / 2);
  }
  for (auto& m : out.matches) {
    m.residual_mm =
        (out.transform.apply(patient[m.patient - 1].centroid) - atlas[m.atlas - 1].centroid).norm();
  }
  out.unmatched_patient = np - static_cast<int>(out.matches.size());
  out.unmatched_atlas = na - static_cast<int>(out.matches.size());
  return out;
}

std::vector<GraphMatch> match_hierarchy(const segmentation::HierarchicalSegmentation& patient,
                                        const segmentation::HierarchicalSegmentation& atlas,
                                        const Similarity& alignment, const MatchOptions& o) {
  const int levels = static_cast<int>(patient.levels.size());
  if (levels == 0 || static_cast<int>(atlas.levels.size()) != levels)
    throw InvalidInputError("matching: the two segmentations have different numbers of levels");
  std::vector<GraphMatch> out(static_cast<std::size_t>(levels));
  out[levels - 1] =
      match_nodes(patient.levels[levels - 1].nodes, atlas.levels[levels - 1].nodes, alignment, o);
  MatchOptions fine = o;
  fine.refit_rounds = std::min(o.refit_rounds, 1);
  for (int k = levels - 2; k >= 0; --k) {
    const auto& coarse = out[k + 1];
    std::vector<int> partner(patient.levels[k + 1].nodes.size() + 1, 0);  // coarse patient id -> atlas id
    std::vector<char> atlas_matched(atlas.levels[k + 1].nodes.size() + 1, 0);
    for (const auto& m : coarse.matches) {
      partner[m.patient] = m.atlas;
      atlas_matched[m.atlas] = 1;
    }
    const auto& pn = patient.levels[k].nodes;
    const auto& an = atlas.levels[k].nodes;
    const auto allowed = [&](int p, int a) {
      const int pp = pn[p - 1].parent, ap = an[a - 1].parent;
      return partner[pp] != 0 ? partner[pp] == ap : !atlas_matched[ap];
    };
    out[k] = match_nodes(pn, an, coarse.transform, fine, allowed);
  }
  return out;
}

GraphSimilarity graph_similarity(const segmentation::LevelSegmentation& a,
                                 const segmentation::LevelSegmentation& b, const GraphMatch& match) {
  GraphSimilarity s;
  s.nodes_a = static_cast<int>(a.nodes.size());
  s.nodes_b = static_cast<int>(b.nodes.size());
  s.edges_a = static_cast<int>(a.edges.size());
  s.edges_b = static_cast<int>(b.edges.size());
  s.matched = static_cast<int>(match.matches.size());
  std::vector<int> partner(a.nodes.size() + 1, 0);
  for (const auto& m : match.matches) {
    partner[m.patient] = m.atlas;
    s.mean_residual_mm += m.residual_mm;
  }
  if (s.matched > 0) s.mean_residual_mm /= s.matched;
  std::set<std::pair<int, int>> b_edges;
  for (const auto& e : b.edges) b_edges.insert(std::minmax(e.a, e.b));
  for (const auto& e : a.edges) {
    if (partner[e.a] && partner[e.b] && b_edges.count(std::minmax(partner[e.a], partner[e.b])))
      ++s.edges_kept;
  }
  const int total = s.nodes_a + s.nodes_b + s.edges_a + s.edges_b;
  s.fraction_matched = s.nodes_a + s.nodes_b > 0 ? 2.0 * s.matched / (s.nodes_a + s.nodes_b) : 0.0;
  s.edit_distance =
      total > 0 ? static_cast<double>(total - 2 * s.matched - 2 * s.edges_kept) / static_cast<double>(total)
                : 0.0;
  return s;
}

}  // namespace brainmatch::matching
