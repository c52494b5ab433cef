#include "brainmatch/matching/deformation.h"

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <utility>

#include "brainmatch/core/error.h"
#include "brainmatch/matching/nearest.h"
#include "graph_solver.h"

namespace brainmatch::matching {

DeformationGraph::DeformationGraph(Similarity pre, std::vector<Eigen::Vector3d> nodes, int neighbours)
    : pre_(std::move(pre)),
      nodes_(std::make_shared<const std::vector<Eigen::Vector3d>>(std::move(nodes))),
      affine_(nodes_->size(), Eigen::Matrix3d::Identity()),
      translation_(nodes_->size(), Eigen::Vector3d::Zero()),
      neighbours_(neighbours) {
  if (!nodes_->empty()) tree_ = std::make_shared<const NearestPoints>(*nodes_);
}

void DeformationGraph::influence(const Eigen::Vector3d& y, std::vector<int>* idx,
                                 std::vector<double>* w) const {
  // The k-d tree's k + 1 nearest nodes (exact; ties in the tree's fixed order).
  const int k = std::min<int>(neighbours_ + 1, static_cast<int>(nodes_->size()));
  std::vector<std::pair<double, int>> best;
  for (const auto& [i, d2] : tree_->nearest(y, k)) best.emplace_back(d2, i);
  idx->clear();
  w->clear();
  const int use = std::max(1, k - 1);
  const double dmax = std::sqrt(best[k - 1].first) + 1e-9;
  double sum = 0;
  for (int i = 0; i < use; ++i) {
    const double a = 1.0 - std::sqrt(best[i].first) / dmax;
    idx->push_back(best[i].second);
    w->push_back(a * a + 1e-12);
    sum += w->back();
  }
  for (auto& x : *w) x /= sum;
}

Eigen::Vector3d DeformationGraph::apply(const Eigen::Vector3d& x) const {
  Eigen::Vector3d y = pre_.apply(x);
  if (nodes_->empty()) return y;
  // influence() and carry() without their vectors (apply runs for every vertex and voxel);
  // the same arithmetic in the same order, so the same result.
  constexpr int kMax = 16;
  const int k = std::min<int>(neighbours_ + 1, static_cast<int>(nodes_->size()));
  if (k > kMax) {
    std::vector<int> idx;
    std::vector<double> w;
    influence(y, &idx, &w);
    return carry(y, idx, w);
  }
  unsigned index[kMax];
  double d2[kMax], w[kMax];
  tree_->nearest(y, k, index, d2);
  const int use = std::max(1, k - 1);
  const double dmax = std::sqrt(d2[k - 1]) + 1e-9;
  double sum = 0;
  for (int i = 0; i < use; ++i) {
    const double a = 1.0 - std::sqrt(d2[i]) / dmax;
    w[i] = a * a + 1e-12;
    sum += w[i];
  }
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  for (int i = 0; i < use; ++i) {
    const int n = static_cast<int>(index[i]);
    out += (w[i] / sum) * (affine_[n] * (y - (*nodes_)[n]) + (*nodes_)[n] + translation_[n]);
  }
  return out;
}

Eigen::Vector3d DeformationGraph::carry(const Eigen::Vector3d& y, const std::vector<int>& idx,
                                        const std::vector<double>& w) const {
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < idx.size(); ++i) {
    const int k = idx[i];
    out += w[i] * (affine_[k] * (y - (*nodes_)[k]) + (*nodes_)[k] + translation_[k]);
  }
  return out;
}

double DeformationGraph::largest_displacement() const {
  double d = 0;
  for (const auto& t : translation_) d = std::max(d, t.norm());
  return d;
}

namespace {

// A regular axis-aligned grid of nodes over a point set and each point's trilinear weights.
class NodeGrid {
 public:
  NodeGrid(const std::vector<Eigen::Vector3d>& points, double spacing) : spacing_(spacing) {
    Eigen::Vector3d lo = points.front(), hi = points.front();
    for (const auto& p : points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    // Half a spacing beyond the points on every side, at least two nodes per axis.
    origin_ = lo.array() - 0.5 * spacing;
    for (int a = 0; a < 3; ++a)
      size_[a] = std::max(2, static_cast<int>(std::ceil((hi[a] - origin_[a]) / spacing)) + 1);
  }
  int nodes() const { return size_[0] * size_[1] * size_[2]; }
  const std::array<int, 3>& size() const { return size_; }
  // The 8 nodes of p's cell and their weights (p inside the grid by construction).
  void stencil(const Eigen::Vector3d& p, int* node, double* weight) const {
    int base[3];
    double frac[3];
    for (int a = 0; a < 3; ++a) {
      const double c = std::clamp((p[a] - origin_[a]) / spacing_, 0.0, size_[a] - 1.000001);
      base[a] = std::min(static_cast<int>(c), size_[a] - 2);
      frac[a] = c - base[a];
    }
    for (int corner = 0; corner < 8; ++corner) {
      double w = 1;
      int index = 0;
      for (int a = 2; a >= 0; --a) {
        const int bit = (corner >> a) & 1;
        w *= bit ? frac[a] : 1.0 - frac[a];
        index = index * size_[a] + base[a] + bit;
      }
      node[corner] = index;
      weight[corner] = w;
    }
  }

 private:
  Eigen::Vector3d origin_;
  double spacing_;
  std::array<int, 3> size_{};
};

// The smooth intensity ratio (DeformationOptions::ratio_spacing_mm) at each point: m
// trilinear on the grid with I_a ~ m a, a = gain I_p + bias, by robust least squares against
// a membrane energy and a weak pull to 1 (so that nodes without data stay at 1). `node` and
// `weight` hold 8 entries per point (NodeGrid::stencil); points not `inside` are left out and
// get the field's value too.
std::vector<double> fit_intensity_ratio(const NodeGrid& grid, const std::vector<int>& node,
                                        const std::vector<double>& weight, const std::vector<double>& patient,
                                        const std::vector<double>& atlas, const std::vector<char>& inside,
                                        double smoothness) {
  constexpr double kPrior = 1e-3;
  constexpr int kRounds = 3;
  const std::size_t count = patient.size();
  const int nodes = grid.nodes();
  std::vector<double> ratio(count, 1.0);
  double ref = 0, used = 0;
  for (std::size_t i = 0; i < count; ++i)
    if (inside[i]) {
      ref += std::abs(patient[i]);
      used += 1;
    }
  if (used < 10 || !(ref > 0)) return ratio;
  ref /= used;
  const auto& size = grid.size();
  const int sy = size[0], sz = size[0] * size[1];
  // The normal matrix by node and neighbour offset: 27 slots, since both ends of an entry are
  // corners of one cell (NodeGrid::stencil's order: bit 0 of the corner steps i, bit 1 j, bit 2 k).
  int slot[8][8];
  for (int c = 0; c < 8; ++c)
    for (int e = 0; e < 8; ++e)
      slot[c][e] = (((e >> 2) & 1) - ((c >> 2) & 1) + 1) * 9 + (((e >> 1) & 1) - ((c >> 1) & 1) + 1) * 3 +
                   ((e & 1) - (c & 1) + 1);
  std::vector<double> m(static_cast<std::size_t>(nodes), 1.0), band(27 * static_cast<std::size_t>(nodes));
  Eigen::VectorXd b(nodes);
  double scale = 0;  // Huber's threshold, from the previous round's residuals
  std::vector<double> residual;
  for (int round = 0; round < kRounds; ++round) {
    std::fill(band.begin(), band.end(), 0.0);
    b.setZero();
    residual.clear();
    for (std::size_t i = 0; i < count; ++i) {
      if (!inside[i]) continue;
      const int* nd = &node[8 * i];
      const double* wt = &weight[8 * i];
      const double a = patient[i] / ref, t = atlas[i] / ref;
      double mi = 0;
      for (int c = 0; c < 8; ++c) mi += wt[c] * m[nd[c]];
      const double r = std::abs(mi * a - t);
      residual.push_back(r);
      const double w = scale > 0 && r > scale ? scale / r : 1.0;
      for (int c = 0; c < 8; ++c) {
        b[nd[c]] += w * wt[c] * a * t;
        for (int e = 0; e < 8; ++e) band[27 * nd[c] + slot[c][e]] += w * wt[c] * wt[e] * a * a;
      }
    }
    std::nth_element(residual.begin(), residual.begin() + static_cast<std::ptrdiff_t>(residual.size() / 2),
                     residual.end());
    scale = 1.345 * 1.4826 * residual[residual.size() / 2];
    std::vector<Eigen::Triplet<double>> entries;
    entries.reserve(static_cast<std::size_t>(nodes) * 34);
    for (int k = 0; k < size[2]; ++k)
      for (int j = 0; j < size[1]; ++j)
        for (int i = 0; i < size[0]; ++i) {
          const int p = i + j * sy + k * sz;
          const int degree =
              (i > 0) + (i + 1 < size[0]) + (j > 0) + (j + 1 < size[1]) + (k > 0) + (k + 1 < size[2]);
          entries.emplace_back(p, p, kPrior + smoothness * degree);
          b[p] += kPrior;
          if (i > 0) entries.emplace_back(p, p - 1, -smoothness);
          if (i + 1 < size[0]) entries.emplace_back(p, p + 1, -smoothness);
          if (j > 0) entries.emplace_back(p, p - sy, -smoothness);
          if (j + 1 < size[1]) entries.emplace_back(p, p + sy, -smoothness);
          if (k > 0) entries.emplace_back(p, p - sz, -smoothness);
          if (k + 1 < size[2]) entries.emplace_back(p, p + sz, -smoothness);
          for (int dk = -1; dk <= 1; ++dk)
            for (int dj = -1; dj <= 1; ++dj)
              for (int di = -1; di <= 1; ++di) {
                const double v = band[27 * p + (dk + 1) * 9 + (dj + 1) * 3 + (di + 1)];
                if (v != 0) entries.emplace_back(p, p + di + dj * sy + dk * sz, v);
              }
        }
    Eigen::SparseMatrix<double> A(nodes, nodes);
    A.setFromTriplets(entries.begin(), entries.end());
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
    if (solver.info() != Eigen::Success) return ratio;
    const Eigen::VectorXd x = solver.solve(b);
    for (int p = 0; p < nodes; ++p) m[p] = x[p];
  }
  for (std::size_t i = 0; i < count; ++i) {
    double mi = 0;
    for (int c = 0; c < 8; ++c) mi += weight[8 * i + c] * m[node[8 * i + c]];
    ratio[i] = mi;
  }
  return ratio;
}

}  // namespace

void DeformationOptions::validate() const {
  if (!(node_spacing_mm > 1)) throw InvalidInputError("deformation: node spacing must exceed 1 mm");
  if (neighbours < 1 || neighbours > 12) throw InvalidInputError("deformation: neighbours must lie in 1..12");
  if (outer_iterations < 1 || samples < 10)
    throw InvalidInputError("deformation: bad iteration or sample count");
  if (!(reverse_weight >= 0) || !std::isfinite(reverse_weight))
    throw InvalidInputError("deformation: the reverse pair weight must be a non-negative number");
  if (!(function_tolerance > 0 && function_tolerance < 1))
    throw InvalidInputError("deformation: the function tolerance must lie in (0, 1)");
  if (!(min_normal_cos >= -1 && min_normal_cos <= 1))
    throw InvalidInputError("deformation: min_normal_cos must lie in [-1, 1] (-1: pairs regardless of normals)");
  if (!(landmark_weight >= 0) || !std::isfinite(landmark_weight))
    throw InvalidInputError("deformation: the landmark weight must be a non-negative number");
  if (!(max_surface_offset_mm > 0 && max_surface_offset_mm <= 5))
    throw InvalidInputError("deformation: the largest surface offset must lie in (0, 5] mm");
  if (intensity_iterations < 0 || !(intensity_weight >= 0) || !std::isfinite(intensity_weight) ||
      !(max_intensity_step_mm > 0) || !std::isfinite(max_intensity_step_mm) ||
      !(ratio_spacing_mm == 0 || ratio_spacing_mm >= 2) || !std::isfinite(ratio_spacing_mm) ||
      !(ratio_smoothness >= 0) || !std::isfinite(ratio_smoothness))
    throw InvalidInputError(
        "deformation: bad intensity pair settings (iterations >= 0, weight >= 0, step > 0, ratio grid 0 "
        "or >= 2 mm, ratio smoothness >= 0)");
  if (facing_candidates < 1 || facing_candidates > 64)
    throw InvalidInputError("deformation: facing_candidates must lie in 1..64");
}

namespace {

using detail::GraphProblem;
using detail::GraphSolveOptions;
using detail::GraphSolveSummary;
using detail::GraphTerm;
using detail::solve_graph;

// Points split by an integer key (keys below 0 left out), a k-d tree per key.
class KeyedTrees {
 public:
  KeyedTrees(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& key) {
    for (std::size_t i = 0; i < key.size(); ++i) {
      if (key[i] < 0) continue;
      points_[key[i]].push_back(points[i]);
      index_[key[i]].push_back(static_cast<int>(i));
    }
    for (const auto& [k, pts] : points_) trees_[k] = std::make_unique<NearestPoints>(pts);
  }
  //! The nearest point of this key (its index in the constructor's points, squared
  //! distance); (-1, infinity) when no point has it.
  std::pair<int, double> nearest(int key, const Eigen::Vector3d& q) const {
    const auto it = trees_.find(key);
    if (it == trees_.end()) return {-1, std::numeric_limits<double>::infinity()};
    const auto [j, d2] = it->second->nearest(q);
    return {index_.at(key)[j], d2};
  }
  //! The nearest of the `k` nearest points of this key whose normal (`normals`, indexed as
  //! the constructor's points) makes a cosine of at least `min_cos` with `n`; (-1, infinity)
  //! when none does.
  std::pair<int, double> nearest_facing(int key, const Eigen::Vector3d& q, const Eigen::Vector3d& n,
                                        const std::vector<Eigen::Vector3d>& normals, double min_cos, int k) const {
    const auto it = trees_.find(key);
    if (it == trees_.end()) return {-1, std::numeric_limits<double>::infinity()};
    const auto& index = index_.at(key);
    for (const auto& [j, d2] : it->second->nearest(q, k))
      if (normals[index[j]].dot(n) >= min_cos) return {index[j], d2};
    return {-1, std::numeric_limits<double>::infinity()};
  }

 private:
  std::map<int, std::vector<Eigen::Vector3d>> points_;  // the trees refer to these
  std::map<int, std::vector<int>> index_;
  std::map<int, std::unique_ptr<NearestPoints>> trees_;
};

std::vector<Eigen::Vector3d> spaced_sample(const std::vector<Eigen::Vector3d>& points, double spacing) {
  // Greedy in index order: a point becomes a node when no node lies within `spacing`.
  std::vector<Eigen::Vector3d> nodes;
  const double s2 = spacing * spacing;
  for (const auto& p : points) {
    bool near = false;
    for (const auto& g : nodes) {
      if ((g - p).squaredNorm() < s2) {
        near = true;
        break;
      }
    }
    if (!near) nodes.push_back(p);
  }
  return nodes;
}

// The classes as keys of KeyedTrees (0 convex, 1 concave).
std::vector<int> class_keys(const std::vector<PointClass>& cls) {
  std::vector<int> keys;
  keys.reserve(cls.size());
  for (const PointClass c : cls) keys.push_back(static_cast<int>(c));
  return keys;
}

}  // namespace

std::vector<int> concave_flags(const curvature::Curvature& c) {
  std::vector<int> f;
  f.reserve(c.classes.size());
  for (auto cls : c.classes) f.push_back(curvature::is_concave(cls) ? 1 : 0);
  return f;
}

ClassedPoints classed_points(const mesh::TriangleMesh& m, const curvature::Curvature& c) {
  std::vector<PointClass> cls;
  cls.reserve(c.classes.size());
  for (auto k : c.classes)
    cls.push_back(curvature::is_concave(k) ? PointClass::kConcave : PointClass::kConvex);
  return {m.vertices, c.normals, std::move(cls), {}};
}

void assign_sulcus_groups(const std::vector<int>& patient_sulcus, const std::vector<int>& atlas_sulcus,
                          const GraphMatch& match, ClassedPoints* moving, ClassedPoints* fixed) {
  if (patient_sulcus.size() != moving->points.size() || atlas_sulcus.size() != fixed->points.size())
    throw InvalidInputError("sulcus groups: one sulcus id per point is needed on both sides");
  std::map<int, int> to_atlas;
  for (const auto& m : match.matches) to_atlas[m.patient] = m.atlas;
  moving->group.assign(moving->points.size(), -1);
  for (std::size_t v = 0; v < moving->points.size(); ++v) {
    const auto it = to_atlas.find(patient_sulcus[v]);
    if (moving->cls[v] == PointClass::kConcave && it != to_atlas.end()) moving->group[v] = it->second;
  }
  fixed->group.assign(fixed->points.size(), -1);
  for (std::size_t v = 0; v < fixed->points.size(); ++v)
    if (fixed->cls[v] == PointClass::kConcave && atlas_sulcus[v] > 0) fixed->group[v] = atlas_sulcus[v];
}

DeformationGraph fit_deformation(const ClassedPoints& moving, const ClassedPoints& fixed,
                                 const Similarity& pre,
                                 const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& landmarks,
                                 const DeformationOptions& o, const IntensityPairs* intensity) {
  o.validate();
  const bool imaged = intensity != nullptr && o.intensity_iterations > 0 && !intensity->points.empty();
  if (imaged && (intensity->values.size() != intensity->points.size() || !intensity->atlas))
    throw InvalidInputError("deformation: intensity pairs need a value per point and the atlas image");
  for (const ClassedPoints* p : {&moving, &fixed}) {
    if (p->normals.size() != p->points.size() || p->cls.size() != p->points.size() ||
        (!p->group.empty() && p->group.size() != p->points.size()))
      throw InvalidInputError("deformation: normals, classes and groups must be given per point");
  }
  std::vector<Eigen::Vector3d> y(moving.points.size());
  for (std::size_t i = 0; i < y.size(); ++i) y[i] = pre.apply(moving.points[i]);
  DeformationGraph graph(pre, spaced_sample(y, o.node_spacing_mm), o.neighbours);
  const int nn = static_cast<int>(graph.nodes().size());
  // One parameter block per node: A_k column-major (0-8), then t_k (9-11). One block of 12
  // instead of two (9 and 3) halves the Jacobian's cells and gives the Jacobi preconditioner
  // the node's whole 12 x 12 block.
  std::vector<std::array<double, 12>> params(static_cast<std::size_t>(nn), {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0});
  // Node neighbourhoods for the smoothness term: each node's `neighbours` nearest nodes.
  std::vector<std::vector<int>> near(static_cast<std::size_t>(nn));
  if (nn > 1) {
    const NearestPoints node_tree(graph.nodes());
    for (int j = 0; j < nn; ++j) {
      for (const auto& [k, d2] : node_tree.nearest(graph.nodes()[j], std::min(o.neighbours + 1, nn)))
        if (k != j) near[j].push_back(k);
    }
  }
  // The fixed points by class and by group, and the pairing rule shared by both directions.
  const KeyedTrees fixed_by_class(fixed.points, class_keys(fixed.cls));
  const bool grouped = !moving.group.empty() && !fixed.group.empty();
  const KeyedTrees fixed_by_group(fixed.points, grouped ? fixed.group : std::vector<int>{});
  const double max2 = o.max_pair_mm * o.max_pair_mm;
  const bool facing = o.min_normal_cos > -1;
  const auto partner = [max2, facing, &o](const KeyedTrees& by_group, const KeyedTrees& by_class, int group,
                                          int cls, const Eigen::Vector3d& q, const Eigen::Vector3d& n,
                                          const std::vector<Eigen::Vector3d>& normals) {
    const auto find = [&](const KeyedTrees& trees, int key) {
      return facing ? trees.nearest_facing(key, q, n, normals, o.min_normal_cos, o.facing_candidates)
                    : trees.nearest(key, q);
    };
    if (group >= 0) {
      const auto [j, d2] = find(by_group, group);
      if (j >= 0 && d2 <= max2) return j;
    }
    const auto [j, d2] = find(by_class, cls);
    return j >= 0 && d2 <= max2 ? j : -1;
  };
  const std::size_t stride =
      std::max<std::size_t>(1, moving.points.size() / static_cast<std::size_t>(o.samples));
  // The strided samples and their nodes: the pre-aligned points do not move, so their
  // influences hold for every outer iteration.
  struct Influence {
    std::vector<int> idx;
    std::vector<double> w;
  };
  std::vector<std::size_t> sampled;
  std::vector<Influence> sample_influence;
  for (std::size_t i = 0; i < moving.points.size(); i += stride) {
    sampled.push_back(i);
    sample_influence.emplace_back();
    graph.influence(y[i], &sample_influence.back().idx, &sample_influence.back().w);
  }
  std::vector<Influence> landmark_influence(landmarks.size());
  for (std::size_t l = 0; l < landmarks.size(); ++l)
    graph.influence(pre.apply(landmarks[l].first), &landmark_influence[l].idx, &landmark_influence[l].w);
  // The surfaces' offset along the normals (keep_surface_offset), one parameter of every
  // point-to-plane pair, estimated with the map.
  double offset = 0;
  const auto add_carried = [&](GraphProblem* problem, const Eigen::Vector3d& yi, const Influence& inf,
                               const Eigen::Vector3d& q, const Eigen::Vector3d& n, bool plane, double weight,
                               bool shared_offset = true) {
    GraphTerm t;
    t.first = static_cast<int>(problem->influence_node.size());
    t.count = static_cast<int>(inf.idx.size());
    problem->influence_node.insert(problem->influence_node.end(), inf.idx.begin(), inf.idx.end());
    problem->influence_weight.insert(problem->influence_weight.end(), inf.w.begin(), inf.w.end());
    t.y = yi;
    t.q = q;
    t.n = n;
    t.plane = plane;
    t.offset = plane && shared_offset && o.keep_surface_offset;
    t.weight = weight;
    problem->terms.push_back(t);
  };
  const auto sync = [&] {  // the parameter blocks into the graph
    for (int k = 0; k < nn; ++k) {
      graph.affine()[k] = Eigen::Map<const Eigen::Matrix3d>(params[k].data());
      graph.translation()[k] = Eigen::Vector3d(params[k][9], params[k][10], params[k][11]);
    }
  };
  // The intensity pairs' patient points, their influences, and the linear intensity map
  // (patient -> atlas scale) with the gradient scale, fitted at the first intensity iteration.
  std::vector<Influence> voxel_influence;
  std::vector<Eigen::Vector3d> voxel_y;
  if (imaged) {
    voxel_influence.resize(intensity->points.size());
    voxel_y.resize(intensity->points.size());
    for (std::size_t i = 0; i < intensity->points.size(); ++i) {
      voxel_y[i] = pre.apply(intensity->points[i]);
      graph.influence(voxel_y[i], &voxel_influence[i].idx, &voxel_influence[i].w);
    }
  }
  double gain = 1, bias = 0, gradient_scale = 1;
  // The intensity ratio's grid and the voxels' stencils on it (the pre-aligned points do not move).
  std::vector<int> ratio_node;
  std::vector<double> ratio_weight;
  std::unique_ptr<NodeGrid> ratio_grid;
  if (imaged && o.ratio_spacing_mm > 0) {
    ratio_grid = std::make_unique<NodeGrid>(voxel_y, o.ratio_spacing_mm);
    ratio_node.resize(8 * voxel_y.size());
    ratio_weight.resize(8 * voxel_y.size());
    for (std::size_t i = 0; i < voxel_y.size(); ++i)
      ratio_grid->stencil(voxel_y[i], &ratio_node[8 * i], &ratio_weight[8 * i]);
  }
  IntensityFit intensity_fit;
  const int total_iterations = o.outer_iterations + (imaged ? o.intensity_iterations : 0);
  // The dense pairs both ways: (moving sample, fixed point, weight).
  struct Pair {
    std::size_t sample;
    std::size_t fixed;
    double weight;
  };
  std::vector<Pair> pairs;
  for (int outer = 0; outer < total_iterations; ++outer) {
    sync();
    GraphProblem problem;
    problem.nodes = graph.nodes();
    for (int j = 0; j < nn; ++j)
      for (int k : near[j]) problem.edges.emplace_back(j, k);
    problem.rigidity_weight = o.rigidity_weight;
    problem.smoothness_weight = o.smoothness_weight;
    problem.huber = o.huber_mm;
    problem.offset_bound = o.max_surface_offset_mm;
    for (std::size_t l = 0; l < (o.landmark_weight > 0 ? landmarks.size() : 0); ++l) {
      add_carried(&problem, pre.apply(landmarks[l].first), landmark_influence[l], landmarks[l].second,
                  Eigen::Vector3d::Zero(), false, o.landmark_weight);
    }
    // The surface pairs are re-paired in the surface iterations; the intensity iterations
    // keep the last ones (the same labels on the same brain and on 5 OASIS-TRT-20 pairs to
    // 0.001, the deformation 0.88 -> 0.77 s on OASIS-02).
    if (outer < o.outer_iterations) {
      // The strided samples' current images (used by the pairs both ways), in sample order.
      std::vector<Eigen::Vector3d> image(sampled.size());
      for (std::size_t s = 0; s < sampled.size(); ++s)
        image[s] = graph.carry(y[sampled[s]], sample_influence[s].idx, sample_influence[s].w);
      pairs.clear();
      for (std::size_t s = 0; s < sampled.size(); ++s) {
        const std::size_t i = sampled[s];
        const int f = partner(fixed_by_group, fixed_by_class, grouped ? moving.group[i] : -1,
                              static_cast<int>(moving.cls[i]), image[s],
                              pre.apply_direction(moving.normals[i]), fixed.normals);
        if (f >= 0) pairs.push_back({s, static_cast<std::size_t>(f), o.dense_weight});
      }
      if (o.reverse_weight > 0) {
        // Reverse pairs: from strided fixed points to the moving samples' current images.
        std::vector<int> sample_cls(sampled.size()), sample_group(grouped ? sampled.size() : 0);
        std::vector<Eigen::Vector3d> sample_normal(facing ? sampled.size() : 0);
        for (std::size_t s = 0; s < sampled.size(); ++s) {
          sample_cls[s] = static_cast<int>(moving.cls[sampled[s]]);
          if (grouped) sample_group[s] = moving.group[sampled[s]];
          if (facing) sample_normal[s] = pre.apply_direction(moving.normals[sampled[s]]);
        }
        const KeyedTrees images_by_class(image, sample_cls), images_by_group(image, sample_group);
        const std::size_t fixed_stride =
            std::max<std::size_t>(1, fixed.points.size() / static_cast<std::size_t>(o.samples));
        for (std::size_t f = 0; f < fixed.points.size(); f += fixed_stride) {
          const int m =
              partner(images_by_group, images_by_class, grouped ? fixed.group[f] : -1,
                      static_cast<int>(fixed.cls[f]), fixed.points[f], fixed.normals[f], sample_normal);
          if (m >= 0) pairs.push_back({static_cast<std::size_t>(m), f, o.reverse_weight});
        }
      }
    }
    for (const Pair& p : pairs)
      add_carried(&problem, y[sampled[p.sample]], sample_influence[p.sample], fixed.points[p.fixed],
                  fixed.normals[p.fixed], true, p.weight);
    if (outer >= o.outer_iterations) {
      // Intensity pairs at the voxels' current images: r = (I_a(x0) + g . (x - x0) - I_p) / G.
      const std::size_t count = intensity->points.size();
      std::vector<double> value(count, 0.0);
      std::vector<Eigen::Vector3d> grad(count, Eigen::Vector3d::Zero()), at(count);
      std::vector<char> inside(count, 0);
      for (std::size_t i = 0; i < count; ++i) {
        at[i] = graph.carry(voxel_y[i], voxel_influence[i].idx, voxel_influence[i].w);
        inside[i] = intensity->atlas(at[i], &value[i], &grad[i]) ? 1 : 0;
      }
      if (outer == o.outer_iterations) {
        // I_a = gain I_p matching the two sides' means over the voxels inside, or with an
        // offset, I_a = gain I_p + bias matching their means and spreads (a regression would
        // shrink the gain by the map's remaining error); and G the median |g|.
        double n = 0, sp = 0, sa = 0, spp = 0, saa = 0;
        std::vector<double> len;
        for (std::size_t i = 0; i < count; ++i) {
          if (!inside[i]) continue;
          const double xp = intensity->values[i], xa = value[i];
          n += 1;
          sp += xp;
          sa += xa;
          spp += xp * xp;
          saa += xa * xa;
          len.push_back(grad[i].norm());
        }
        if (n < 10) break;
        const double mp = sp / n, ma = sa / n;
        const double vp = spp / n - mp * mp, va = saa / n - ma * ma;
        if (!(vp > 0) || !(va > 0) || !(mp > 0) || !(ma > 0)) break;
        gain = o.intensity_offset ? std::sqrt(va / vp) : ma / mp;
        bias = o.intensity_offset ? ma - gain * mp : 0.0;
        std::nth_element(len.begin(), len.begin() + static_cast<std::ptrdiff_t>(len.size() / 2), len.end());
        gradient_scale = len[len.size() / 2];
        if (!(gradient_scale > 0)) break;
        intensity_fit.gain = gain;
        intensity_fit.bias = bias;
        intensity_fit.gradient_scale = gradient_scale;
      }
      intensity_fit.pairs = 0;
      ++intensity_fit.iterations;
      // The patient's intensities on the atlas's scale: the linear map, then the ratio.
      std::vector<double> expected(count);
      for (std::size_t i = 0; i < count; ++i) expected[i] = gain * intensity->values[i] + bias;
      if (ratio_grid) {
        const auto ratio = fit_intensity_ratio(*ratio_grid, ratio_node, ratio_weight, expected, value, inside,
                                               o.ratio_smoothness);
        intensity_fit.ratio_low = *std::min_element(ratio.begin(), ratio.end());
        intensity_fit.ratio_high = *std::max_element(ratio.begin(), ratio.end());
        for (std::size_t i = 0; i < count; ++i) expected[i] *= ratio[i];
      }
      for (std::size_t i = 0; i < count; ++i) {
        if (!inside[i]) continue;
        const double g2 = grad[i].squaredNorm();
        if (!(g2 > 0)) continue;
        const double dv = value[i] - expected[i];
        if (std::abs(dv) > o.max_intensity_step_mm * std::sqrt(g2)) continue;
        add_carried(&problem, voxel_y[i], voxel_influence[i], at[i] - (dv / g2) * grad[i],
                    grad[i] / gradient_scale, true, o.intensity_weight, false);
        ++intensity_fit.pairs;
      }
    }
    const int dense = static_cast<int>(pairs.size());
    if (dense + (o.landmark_weight > 0 ? static_cast<int>(landmarks.size()) : 0) < 10) break;
    GraphSolveOptions so;
    so.max_iterations = 15;
    so.max_linear_iterations = 100;
    // Stop when an iteration lowers the cost by less than 1e-4 of it (1e-6, Ceres's default,
    // took 8-10 iterations instead of 4-6 per solve on OASIS-TRT-20 for the same Dice to
    // 0.001).
    so.function_tolerance = o.function_tolerance;
    const GraphSolveSummary summary = solve_graph(problem, so, &params, &offset);
    if (!std::isfinite(summary.final_cost))
      throw SolverError("deformation: the fit diverged (a non-finite cost)");
  }
  sync();
  graph.set_surface_offset(offset);
  graph.set_intensity_fit(intensity_fit);
  return graph;
}

}  // namespace brainmatch::matching
