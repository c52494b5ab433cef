// Placement: clusters of nearly touching sulci (a root and 1..3 leaves) far from everything else.
#include <algorithm>
#include <cmath>
#include <utility>

#include "brainmatch/core/error.h"
#include "detail.h"

namespace brainmatch::phantom::detail {

namespace {

class Placer {
 public:
  Placer(const BodyParams& body, const PhantomOptions& o, Rng& rng) : body_(body), o_(o), rng_(rng) {
    width_min_ = kWidthMinVoxels * o.voxel_mm;
    width_max_ = std::min(kWidthMaxVoxels * o.voxel_mm, kWidthMaxMm);
    // Longest centre line: K stadiums of radius r = kFarMin / 2 + mean half-width around
    // lines of mean length must fit into kPackingDensity of the usable body surface.
    const double r = 0.5 * kFarMin + 0.25 * (width_min_ + width_max_);
    const double mean_length = (kPackingDensity * usable_area(body) / o.sulci - kPi * r * r) / (2 * r);
    length_max_ = std::clamp(2 * mean_length - kLengthMin, kLengthMaxFloor, kLengthMax);
  }

  //! Places everything; returns the placed sulci in placement order.
  std::vector<Placed> place(int* restarts) {
    const int k = o_.sulci;
    // Neighbour structure: a third to a half of the sulci sit in clusters of 2..4.
    const int with = std::max(2, static_cast<int>(std::lround(k * rng_.uniform(0.34, 0.5))));
    std::vector<int> sizes;
    for (int r = with; r > 0;) {
      int s = r;
      if (r > 3) {
        const double u = rng_.uniform();
        s = u < 0.55 ? 2 : (u < 0.85 ? 3 : 4);
        if (r - s == 1) s = s == 4 ? 3 : s + 1;
      }
      sizes.push_back(s);
      r -= s;
    }
    std::sort(sizes.rbegin(), sizes.rend());
    const int singles = k - with;
    // Which sulci (in placement order) branch: round(K / 4) of them.
    std::vector<int> order(k);
    for (int i = 0; i < k; ++i) order[i] = i;
    shuffle(order);
    branch_.assign(k, false);
    const int branches = std::max(1, static_cast<int>(std::lround(k / 4.0)));
    for (int i = 0; i < branches; ++i) branch_[order[i]] = true;

    for (int attempt = 0; attempt < kMaxRestarts; ++attempt) {
      placed_.clear();
      bool ok = true;
      for (std::size_t c = 0; c < sizes.size() && ok; ++c) ok = place_cluster(static_cast<int>(c), sizes[c]);
      for (int s = 0; s < singles && ok; ++s) ok = place_single(static_cast<int>(sizes.size()) + s);
      if (ok) {
        *restarts = attempt;
        return std::move(placed_);
      }
    }
    throw SolverError("phantom: could not place " + std::to_string(k) +
                      " sulci with the required gaps on this body; use fewer sulci or larger semi-axes");
  }

  void shuffle(std::vector<int>& v) {
    for (int i = static_cast<int>(v.size()) - 1; i > 0; --i) std::swap(v[i], v[rng_.below(i + 1)]);
  }

 private:
  GrooveShape draw_shape(int index, double length_min) {
    GrooveShape s;
    s.width = rng_.uniform(width_min_, width_max_);
    s.depth = rng_.uniform(std::max(kDepthMin, 0.5 * s.width + 1.5), kDepthMax);
    s.length = rng_.uniform(std::min(length_min, length_max_), length_max_);
    s.branch = branch_[index];
    return s;
  }

  //! A groove anywhere away from the pole caps; `fixed` rejects a start point that is already
  //! too close to a placed groove before the walk is made.
  bool draw_root(int index, double length_min, const std::vector<const Groove*>& fixed, Groove* g) {
    const GrooveShape shape = draw_shape(index, length_min);
    const Vector3d u = rng_.unit_vector();
    const double a = rng_.uniform(0.0, 2 * kPi);
    const Vector3d p = project_to_body(body_, u);
    if (std::abs(p.z() / body_.semi_axes_mm.z()) > kPoleLimit - 0.05) return false;
    for (const Groove* h : fixed) {
      const double need = kFarMin + 0.5 * (shape.width + h->width);
      if (soup_distance(h->rim, p, need) < need) return false;
    }
    const Vector3d n = body_normal(body_, p);
    Vector3d e1 = n.cross(Vector3d::UnitZ());
    if (e1.norm() < 1e-6) e1 = n.cross(Vector3d::UnitX());
    e1.normalize();
    const Vector3d dir = std::cos(a) * e1 + std::sin(a) * n.cross(e1);
    return draw_groove(rng_, body_, p, dir, shape, g);
  }

  //! Least rim gap to the non-neighbours among `others`, or -1 when a constraint fails.
  //! `parent` is the index into `others` of the one sulcus it must neighbour (-1: none).
  double check(const Groove& g, const std::vector<const Groove*>& others, int parent, double* parent_gap) {
    if (o_.hemispheres) {  // clear of the fissure, its walls and the ribbon on them
      const double clear = 0.5 * g.width + o_.grey_mm + o_.csf_mm + kFissureClearMm;
      for (const auto* line : {&g.main, &g.branch})
        for (const Vector3d& p : *line)
          if (std::abs(p.x()) < clear) return -1;
    }
    double least = kInf;
    for (int i = 0; i < static_cast<int>(others.size()); ++i) {
      const Groove& h = *others[i];
      if (i == parent) {
        const double rim = rim_gap_of(g, h);
        if (rim < kNearMin || rim > kNearMax) return -1;
        if (solid_gap_of(g, h, kSolidMin) < kSolidMin) return -1;
        *parent_gap = rim;
      } else {
        const double rim = rim_gap_of(g, h, kFarMin);
        if (rim < kFarMin) return -1;
        if (solid_gap_of(g, h, kSolidMin) < kSolidMin) return -1;
        least = std::min(least, rim);
      }
    }
    return least;
  }

  std::vector<const Groove*> placed_grooves() const {
    std::vector<const Groove*> v;
    for (const auto& p : placed_) v.push_back(&p.groove);
    return v;
  }

  enum class Slot { kEnd0, kEnd1, kSide };
  //! Where a leaf sits on its root: beyond an end, or beside it at an arc fraction in [lo, hi].
  struct LeafPlan {
    Slot slot;
    double lo, hi;
  };

  //! Leaf slots of a cluster: never both sides of the root, so the leaves stay far apart.
  std::vector<LeafPlan> leaf_plan(int size) {
    std::vector<LeafPlan> plan;
    if (size == 2) {
      const int r = rng_.below(3);
      plan.push_back({r == 0 ? Slot::kEnd0 : (r == 1 ? Slot::kEnd1 : Slot::kSide), 0.25, 0.75});
    } else if (size == 3) {
      if (rng_.chance(0.4)) {
        plan.push_back({Slot::kEnd0, 0, 0});
        plan.push_back({Slot::kEnd1, 0, 0});
      } else if (rng_.chance(0.5)) {
        plan.push_back({Slot::kEnd0, 0, 0});
        plan.push_back({Slot::kSide, 0.55, 0.8});
      } else {
        plan.push_back({Slot::kEnd1, 0, 0});
        plan.push_back({Slot::kSide, 0.2, 0.45});
      }
    } else {
      plan.push_back({Slot::kEnd0, 0, 0});
      plan.push_back({Slot::kEnd1, 0, 0});
      plan.push_back({Slot::kSide, 0.4, 0.6});
    }
    return plan;
  }

  bool draw_leaf(int index, const Groove& parent, const LeafPlan& plan, Groove* g) {
    const GrooveShape shape = draw_shape(index, kLengthMin);
    const double gap = rng_.uniform(4.6, 6.4);
    const double reach = 0.5 * (parent.width + shape.width) + gap;
    const int n = static_cast<int>(parent.main.size());
    Vector3d from, dir;
    double spread = 35.0;
    if (plan.slot == Slot::kSide) {
      const int i =
          std::clamp(static_cast<int>(std::lround(rng_.uniform(plan.lo, plan.hi) * (n - 1))), 1, n - 2);
      const Vector3d t = tangential(parent.main[i + 1] - parent.main[i - 1], parent.main_n[i]);
      from = parent.main[i];
      dir = parent.main_n[i].cross(t) * (rng_.chance(0.5) ? 1.0 : -1.0);
      spread = 40.0;
    } else if (plan.slot == Slot::kEnd0) {
      from = parent.main[0];
      dir = parent.main[0] - parent.main[1];
    } else {
      from = parent.main[n - 1];
      dir = parent.main[n - 1] - parent.main[n - 2];
    }
    const Walk hop = walk_on_body(body_, from, dir, reach, [](double) { return 0.0; });
    const Vector3d start = hop.points.back();
    const Vector3d turned =
        rotate_about(hop.end_tangent, body_normal(body_, start), rng_.uniform(-spread, spread) * kPi / 180.0);
    return draw_groove(rng_, body_, start, turned, shape, g);
  }

  //! A cluster packs densely: of the first few feasible placements, the one closest to the
  //! sulci already placed.
  bool place_cluster(int cluster, int size) {
    const int first = static_cast<int>(placed_.size());
    const auto fixed = placed_grooves();
    std::vector<Placed> best;
    double best_gap = kInf;
    int feasible = 0;
    for (int root_try = 0; root_try < 1500 && feasible < 3; ++root_try) {
      Groove root;
      if (!draw_root(first, size == 4 ? 32.0 : kLengthMin, fixed, &root)) continue;
      double unused = 0;
      const double least_root = check(root, fixed, -1, &unused);
      if (least_root < 0) continue;
      const std::vector<LeafPlan> plan = leaf_plan(size);
      std::vector<Placed> members;
      members.push_back({std::move(root), cluster, -1, 0});
      double least = least_root;
      bool ok = true;
      for (std::size_t s = 0; s < plan.size() && ok; ++s) {
        ok = false;
        for (int leaf_try = 0; leaf_try < 40 && !ok; ++leaf_try) {
          Groove leaf;
          const int index = first + 1 + static_cast<int>(s);
          if (!draw_leaf(index, members[0].groove, plan[s], &leaf)) continue;
          auto others = fixed;
          for (const auto& m : members) others.push_back(&m.groove);
          double gap = 0;
          const double l = check(leaf, others, static_cast<int>(fixed.size()), &gap);
          if (l < 0) continue;
          least = std::min(least, l);
          members.push_back({std::move(leaf), cluster, first, gap});
          ok = true;
        }
      }
      if (!ok) continue;
      ++feasible;
      if (least < best_gap || best.empty()) {
        best_gap = least;
        best = std::move(members);
      }
    }
    if (feasible == 0) return false;
    for (auto& m : best) placed_.push_back(std::move(m));
    return true;
  }

  //! Singles pack densely too: of the first few feasible candidates, the one closest to the others.
  bool place_single(int cluster) {
    const int index = static_cast<int>(placed_.size());
    const auto fixed = placed_grooves();
    Groove best;
    double best_gap = kInf;
    int feasible = 0;
    for (int t = 0; t < 3000 && feasible < 6; ++t) {
      Groove g;
      if (!draw_root(index, kLengthMin, fixed, &g)) continue;
      double unused = 0;
      const double least = check(g, fixed, -1, &unused);
      if (least < 0) continue;
      ++feasible;
      if (least < best_gap) {
        best_gap = least;
        best = std::move(g);
      }
    }
    if (feasible == 0) return false;
    placed_.push_back({std::move(best), cluster, -1, 0});
    return true;
  }

  const BodyParams& body_;
  const PhantomOptions& o_;
  Rng& rng_;
  double width_min_ = 0, width_max_ = 0;
  double length_max_ = kLengthMax;
  std::vector<bool> branch_;
  std::vector<Placed> placed_;
};

}  // namespace

std::vector<Placed> place_grooves(const BodyParams& body, const PhantomOptions& o, Rng& rng, int* restarts,
                                  std::vector<int>* ids) {
  Placer placer(body, o, rng);
  std::vector<Placed> placed = placer.place(restarts);
  ids->resize(placed.size());
  for (std::size_t i = 0; i < ids->size(); ++i) (*ids)[i] = static_cast<int>(i) + 1;
  placer.shuffle(*ids);
  return placed;
}

}  // namespace brainmatch::phantom::detail
