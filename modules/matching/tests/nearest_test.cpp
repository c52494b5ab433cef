#include "brainmatch/matching/nearest.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

using brainmatch::matching::knn_bound;
using brainmatch::matching::NearestPoints;

namespace {
// Points on a folded sheet (a surface-like cloud) and a walk of queries near it.
std::vector<Eigen::Vector3d> sheet(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-40, 40);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) {
    const double x = u(rng), y = u(rng);
    p.emplace_back(x, y, 6 * std::sin(x / 5) * std::cos(y / 7));
  }
  return p;
}

// The k nearest by brute force: (squared distance, index), nearest first.
std::vector<std::pair<double, unsigned>> brute(const std::vector<Eigen::Vector3d>& p,
                                               const Eigen::Vector3d& q, int k) {
  std::vector<std::pair<double, unsigned>> all;
  for (unsigned i = 0; i < p.size(); ++i) all.emplace_back((p[i] - q).squaredNorm(), i);
  std::partial_sort(all.begin(), all.begin() + k, all.end());
  all.resize(static_cast<std::size_t>(k));
  return all;
}
}  // namespace

TEST(NearestPoints, BoundedWalkGivesTheUnboundedAnswerAndTheExactNeighbours) {
  std::mt19937 rng(7);
  const auto points = sheet(20000, rng);
  const NearestPoints tree(points);
  const int k = 32;
  std::vector<unsigned> a(k), b(k);
  std::vector<double> da(k), db(k);
  Eigen::Vector3d last(-40, -40, 0);
  double last_kth = -1;
  std::normal_distribution<double> step(0, 0.7);
  Eigen::Vector3d q = last;
  for (int i = 0; i < 2000; ++i) {
    q += Eigen::Vector3d(0.08 + std::abs(step(rng)) * 0.1, step(rng) * 0.2, step(rng));
    if (q.x() > 40) q.x() = -40;
    const int na = tree.nearest(q, k, a.data(), da.data());
    const double bound = last_kth >= 0 ? knn_bound(q, last, last_kth) : std::numeric_limits<double>::max();
    const int nb = tree.nearest(q, k, b.data(), db.data(), bound);
    ASSERT_EQ(na, k);
    ASSERT_EQ(nb, k) << "query " << i;
    EXPECT_EQ(a, b) << "query " << i;
    EXPECT_EQ(da, db) << "query " << i;
    if (i % 100 == 0) {
      const auto exact = brute(points, q, k);
      for (int j = 0; j < k; ++j) EXPECT_DOUBLE_EQ(da[j], exact[j].first);
    }
    last = q;
    last_kth = db[k - 1];
  }
}

TEST(NearestPoints, ABoundBelowTheKthDistanceKeepsOnlyThePointsWithinIt) {
  std::mt19937 rng(11);
  const auto points = sheet(5000, rng);
  const NearestPoints tree(points);
  const Eigen::Vector3d q(1, 2, 0);
  const auto exact = brute(points, q, 20);
  const double bound = 0.5 * (exact[9].first + exact[10].first);  // between the 10th and 11th
  std::vector<unsigned> idx(20);
  std::vector<double> d2(20);
  ASSERT_EQ(tree.nearest(q, 20, idx.data(), d2.data(), bound), 10);
  for (int j = 0; j < 10; ++j) EXPECT_EQ(idx[j], exact[j].second);
  EXPECT_EQ(tree.nearest(q, 20, idx.data(), d2.data(), 0.5 * exact[0].first), 0);
}

TEST(NearestPoints, KnnBoundCoversTheNeighboursOfTheEarlierQuery) {
  const Eigen::Vector3d p(0, 0, 0), q(3, 4, 0);  // |q - p| = 5
  EXPECT_GE(knn_bound(q, p, 4.0), 49.0);         // (2 + 5)^2
  EXPECT_LE(knn_bound(q, p, 4.0), 49.0 * (1 + 1e-8));
}

TEST(NearestPoints, NearestFromANearbyAnswerEqualsTheCappedQuery) {
  std::mt19937 rng(5);
  const auto points = sheet(8000, rng);
  const NearestPoints tree(points);
  const int k = 8;
  std::vector<unsigned> a(k), b(k);
  std::vector<double> da(k), db(k);
  Eigen::Vector3d last(-30, 0, 0);
  double last_kth = -1;
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d q(-30 + 0.12 * i, 3 * std::sin(i / 40.0), 1.0);
    const double cap = i % 3 == 0 ? 4.0 : std::numeric_limits<double>::max();  // some queries capped at 2 mm
    const int na = tree.nearest(q, k, a.data(), da.data(), cap);
    const int nb = tree.nearest_from(q, last, last_kth, k, b.data(), db.data(), cap);
    ASSERT_EQ(na, nb) << "query " << i;
    for (int j = 0; j < na; ++j) {
      EXPECT_EQ(a[j], b[j]) << "query " << i;
      EXPECT_EQ(da[j], db[j]) << "query " << i;
    }
    last = q;
    last_kth = nb == k ? db[k - 1] : -1;
  }
}
