// Binary morphology for the brain mask (distances, balls, components, holes).
#include "morphology.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "brainmatch/core/parallel.h"

namespace brainmatch::brainmask::detail {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// 1-D squared distance transform of f (sampled every `w` mm) into d (Felzenszwalb and
// Huttenlocher 2012): d[p] = min_q (w (p - q))^2 + f[q].
void edt_line(const float* f, int n, double w, float* d, int* v, double* z) {
  const double w2 = w * w;
  auto meet = [&](int q, int p) {  // where the parabolas rooted at q and p (p < q) cross
    return ((f[q] + w2 * q * q) - (f[p] + w2 * static_cast<double>(p) * p)) / (2.0 * w2 * (q - p));
  };
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (f[q] == kInf) continue;
    if (k < 0) {
      k = 0;
      v[0] = q;
      z[0] = -1e300;
      z[1] = 1e300;
      continue;
    }
    double s = meet(q, v[k]);
    while (s <= z[k]) {  // z[0] is -inf, so this stops at k = 0
      --k;
      s = meet(q, v[k]);
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = 1e300;
  }
  if (k < 0) {
    std::fill(d, d + n, kInf);
    return;
  }
  int j = 0;
  for (int q = 0; q < n; ++q) {
    while (z[j + 1] < q) ++j;
    const double dq = q - v[j];
    d[q] = static_cast<float>(w2 * dq * dq + f[v[j]]);
  }
}

// Along axis 0 the input is 0 or +inf: the distance to the nearest site in the line, by two
// sweeps (the same values as edt_line gives, w^2 dq^2, without its parabolas).
void binary_line(const std::uint8_t* bits, std::uint8_t target, int n, double w, float cap, float* d, int* near) {
  const double w2 = w * w;
  int last = -1;
  for (int q = 0; q < n; ++q) {
    if (bits[q] == target) last = q;
    near[q] = last;
  }
  last = -1;
  for (int q = n - 1; q >= 0; --q) {
    if (bits[q] == target) last = q;
    int best = near[q];
    if (last >= 0 && (best < 0 || last - q < q - best)) best = last;
    if (best < 0) {
      d[q] = kInf;
    } else {
      const double dq = q - best;
      const auto v = static_cast<float>(w2 * dq * dq);
      d[q] = v > cap ? kInf : v;
    }
  }
}

// Lines along axis 1 or 2 are strided in memory: they are processed kBlock at a time, the
// block's neighbouring lines (consecutive along axis 0) read and written row by row.
constexpr int kBlock = 16;

}  // namespace

std::vector<float> squared_distance(const Bits& bits, const Grid& g, std::uint8_t target, int threads,
                                    float cap) {
  const std::size_t n = g.count();
  const int nx = g.size[0], ny = g.size[1], nz = g.size[2];
  std::vector<float> d(n);
  const auto sx = static_cast<std::size_t>(nx), sxy = sx * ny;
  run_ranges(static_cast<long long>(ny) * nz, 16, threads, [&](long long begin, long long end) {
    std::vector<int> near(nx);
    for (long long line = begin; line < end; ++line)
      binary_line(&bits[line * sx], target, nx, g.spacing[0], cap, &d[line * sx], near.data());
  });
  // Axes 1 and 2: blocks of kBlock lines that neighbour along axis 0.
  for (int axis = 1; axis < 3; ++axis) {
    const int len = g.size[axis];
    const std::size_t stride = axis == 1 ? sx : sxy;
    const int other = axis == 1 ? nz : ny;  // the third axis
    const std::size_t other_stride = axis == 1 ? sxy : sx;
    const int blocks_x = (nx + kBlock - 1) / kBlock;
    run_ranges(static_cast<long long>(blocks_x) * other, 16, threads, [&](long long begin, long long end) {
      std::vector<float> f(static_cast<std::size_t>(len) * kBlock), out(len);
      std::vector<int> v(len);
      std::vector<double> z(len + 1);
      for (long long b = begin; b < end; ++b) {
        const int i0 = static_cast<int>(b % blocks_x) * kBlock, width = std::min(kBlock, nx - i0);
        const std::size_t base = static_cast<std::size_t>(i0) + static_cast<std::size_t>(b / blocks_x) * other_stride;
        for (int t = 0; t < len; ++t) {
          const float* row = &d[base + t * stride];
          for (int c = 0; c < width; ++c) f[static_cast<std::size_t>(c) * len + t] = row[c];
        }
        for (int c = 0; c < width; ++c) {
          float* line = &f[static_cast<std::size_t>(c) * len];
          edt_line(line, len, g.spacing[axis], out.data(), v.data(), z.data());
          for (int t = 0; t < len; ++t) line[t] = out[t] > cap ? kInf : out[t];
        }
        for (int t = 0; t < len; ++t) {
          float* row = &d[base + t * stride];
          for (int c = 0; c < width; ++c) row[c] = f[static_cast<std::size_t>(c) * len + t];
        }
      }
    });
  }
  return d;
}

Box bounding_box(const Bits& bits, const Grid& g) {
  Box b;
  b.lo = g.size;
  const int nx = g.size[0], ny = g.size[1], nz = g.size[2];
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j) {
      const std::uint8_t* row = &bits[(static_cast<std::size_t>(k) * ny + j) * nx];
      int first = -1, last = -1;
      for (int i = 0; i < nx; ++i)
        if (row[i]) {
          if (first < 0) first = i;
          last = i;
        }
      if (first < 0) continue;
      b.lo = {std::min(b.lo[0], first), std::min(b.lo[1], j), std::min(b.lo[2], k)};
      b.hi = {std::max(b.hi[0], last), std::max(b.hi[1], j), std::max(b.hi[2], k)};
    }
  if (b.hi[0] < 0) b = Box{};
  return b;
}

namespace {

// The voxels of `bits` within the bounding box of its set voxels grown by `margin` voxels a
// side (clamped to the grid), as a grid of their own; `origin` is the box's first voxel.
struct Crop {
  std::array<int, 3> origin{0, 0, 0};
  Grid grid;
  Bits bits;
  bool empty = true;
};

Crop crop_around(const Bits& bits, const Grid& g, const std::array<int, 3>& margin) {
  Crop c;
  const Box box = bounding_box(bits, g);
  const auto &lo = box.lo, &hi = box.hi;
  const int nx = g.size[0], ny = g.size[1];
  if (box.empty()) return c;
  c.empty = false;
  for (int a = 0; a < 3; ++a) {
    c.origin[a] = std::max(0, lo[a] - margin[a]);
    c.grid.size[a] = std::min(g.size[a] - 1, hi[a] + margin[a]) - c.origin[a] + 1;
  }
  c.grid.spacing = g.spacing;
  c.bits.resize(c.grid.count());
  for (int k = 0; k < c.grid.size[2]; ++k)
    for (int j = 0; j < c.grid.size[1]; ++j) {
      const std::size_t from = ((static_cast<std::size_t>(k) + c.origin[2]) * ny + j + c.origin[1]) * nx + c.origin[0];
      std::copy_n(&bits[from], c.grid.size[0], &c.bits[(static_cast<std::size_t>(k) * c.grid.size[1] + j) * c.grid.size[0]]);
    }
  return c;
}

// `cropped` (on c's grid) written into a full grid of zeros.
Bits uncrop(const Crop& c, const Bits& cropped, const Grid& g) {
  Bits out(g.count(), 0);
  const int nx = g.size[0], ny = g.size[1];
  for (int k = 0; k < c.grid.size[2]; ++k)
    for (int j = 0; j < c.grid.size[1]; ++j) {
      const std::size_t to = ((static_cast<std::size_t>(k) + c.origin[2]) * ny + j + c.origin[1]) * nx + c.origin[0];
      std::copy_n(&cropped[(static_cast<std::size_t>(k) * c.grid.size[1] + j) * c.grid.size[0]], c.grid.size[0], &out[to]);
    }
  return out;
}

}  // namespace

// Both work in the bounding box of the set, grown by one voxel (erosion: every voxel of that
// ring is outside the set, and is nearer to each voxel of the box than anything beyond it) or by
// r (dilation: nothing farther from the set can be within r), so they give what the whole grid
// gives.
Bits erode(const Bits& bits, const Grid& g, double r, int threads) {
  const Crop c = crop_around(bits, g, {1, 1, 1});
  if (c.empty) return Bits(bits.size(), 0);
  const auto r2 = static_cast<float>(r * r);
  const auto d = squared_distance(c.bits, c.grid, 0, threads, r2);
  Bits out(c.bits.size());
  for (std::size_t q = 0; q < out.size(); ++q) out[q] = c.bits[q] && d[q] > r2;
  return uncrop(c, out, g);
}

Bits dilate(const Bits& bits, const Grid& g, double r, int threads) {
  std::array<int, 3> margin;
  for (int a = 0; a < 3; ++a) margin[a] = static_cast<int>(std::ceil(r / g.spacing[a])) + 1;
  const Crop c = crop_around(bits, g, margin);
  if (c.empty) return Bits(bits.size(), 0);
  const auto r2 = static_cast<float>(r * r);
  const auto d = squared_distance(c.bits, c.grid, 1, threads, r2);
  Bits out(c.bits.size());
  for (std::size_t q = 0; q < out.size(); ++q) out[q] = d[q] <= r2;
  return uncrop(c, out, g);
}

Bits close(const Bits& bits, const Grid& g, double r, int threads) {
  return erode(dilate(bits, g, r, threads), g, r, threads);
}

Bits open(const Bits& bits, const Grid& g, double r, int threads) {
  return dilate(erode(bits, g, r, threads), g, r, threads);
}

std::vector<int> components(const Bits& bits, const Grid& g, std::vector<long long>* sizes) {
  const int nx = g.size[0], ny = g.size[1], nz = g.size[2];
  std::vector<int> label(bits.size(), 0);
  sizes->assign(1, 0);
  std::vector<std::size_t> stack;
  const std::size_t sy = static_cast<std::size_t>(nx), sz = sy * ny;
  int next = 0;
  for (std::size_t s = 0; s < bits.size(); ++s) {
    if (!bits[s] || label[s]) continue;
    ++next;
    long long size = 0;
    label[s] = next;
    stack.push_back(s);
    while (!stack.empty()) {
      const std::size_t q = stack.back();
      stack.pop_back();
      ++size;
      const int i = static_cast<int>(q % sy), j = static_cast<int>((q / sy) % ny),
                k = static_cast<int>(q / sz);
      auto visit = [&](std::size_t r) {
        if (bits[r] && !label[r]) {
          label[r] = next;
          stack.push_back(r);
        }
      };
      if (i > 0) visit(q - 1);
      if (i + 1 < nx) visit(q + 1);
      if (j > 0) visit(q - sy);
      if (j + 1 < ny) visit(q + sy);
      if (k > 0) visit(q - sz);
      if (k + 1 < nz) visit(q + sz);
    }
    sizes->push_back(size);
  }
  return label;
}

Bits largest_component(const Bits& bits, const Grid& g) {
  std::vector<long long> sizes;
  const auto label = components(bits, g, &sizes);
  int best = 0;
  for (int l = 1; l < static_cast<int>(sizes.size()); ++l)
    if (best == 0 || sizes[l] > sizes[best]) best = l;
  Bits out(bits.size(), 0);
  if (best == 0) return out;
  for (std::size_t q = 0; q < bits.size(); ++q) out[q] = label[q] == best;
  return out;
}

Bits fill_holes(const Bits& bits, const Grid& g) {
  // The background reached from the grid's faces (6-connected), filled a run along x at a
  // time: a run is grown to both sides, then each row beside it (j +- 1, k +- 1) gets one seed
  // per stretch of background it touches (a voxel at a time took 0.24 s on OASIS-02's 1 mm
  // grid, a run at a time 0.06 s; perf samples of one run each).
  const int nx = g.size[0], ny = g.size[1], nz = g.size[2];
  const std::size_t sy = static_cast<std::size_t>(nx), sz = sy * ny;
  Bits outside(bits.size(), 0);
  const auto open = [&](std::size_t q) { return !bits[q] && !outside[q]; };
  std::vector<std::size_t> stack;
  // Seeds the open stretches of row (j, k) within [i0, i1].
  const auto seed_row = [&](int j, int k, int i0, int i1) {
    const std::size_t row = sy * j + sz * k;
    for (int i = i0; i <= i1; ++i) {
      if (!open(row + i)) continue;
      stack.push_back(row + i);
      while (i + 1 <= i1 && open(row + i + 1)) ++i;
    }
  };
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j) {
      if (j == 0 || k == 0 || j == ny - 1 || k == nz - 1) {
        seed_row(j, k, 0, nx - 1);
      } else {
        seed_row(j, k, 0, 0);
        seed_row(j, k, nx - 1, nx - 1);
      }
    }
  while (!stack.empty()) {
    const std::size_t q = stack.back();
    stack.pop_back();
    if (!open(q)) continue;  // filled by another run since it was seeded
    const int j = static_cast<int>((q / sy) % ny), k = static_cast<int>(q / sz);
    const std::size_t row = sy * j + sz * k;
    int lo = static_cast<int>(q - row), hi = lo;
    while (lo > 0 && open(row + lo - 1)) --lo;
    while (hi + 1 < nx && open(row + hi + 1)) ++hi;
    std::fill(outside.begin() + static_cast<long>(row + lo),
              outside.begin() + static_cast<long>(row + hi + 1), 1);
    if (j > 0) seed_row(j - 1, k, lo, hi);
    if (j + 1 < ny) seed_row(j + 1, k, lo, hi);
    if (k > 0) seed_row(j, k - 1, lo, hi);
    if (k + 1 < nz) seed_row(j, k + 1, lo, hi);
  }
  Bits out(bits.size());
  for (std::size_t q = 0; q < bits.size(); ++q) out[q] = !outside[q];
  return out;
}

Bits grow_within(const Bits& seed, const Bits& allowed, const Grid& g, int steps) {
  const int nx = g.size[0], ny = g.size[1], nz = g.size[2];
  const std::size_t sy = static_cast<std::size_t>(nx), sz = sy * ny;
  Bits out(seed.size(), 0);
  std::vector<std::size_t> front, next;
  for (std::size_t q = 0; q < seed.size(); ++q)
    if (seed[q] && allowed[q]) {
      out[q] = 1;
      front.push_back(q);
    }
  for (int s = 0; s < steps && !front.empty(); ++s) {
    next.clear();
    for (const std::size_t q : front) {
      const int i = static_cast<int>(q % sy), j = static_cast<int>((q / sy) % ny),
                k = static_cast<int>(q / sz);
      for (int dk = -1; dk <= 1; ++dk)
        for (int dj = -1; dj <= 1; ++dj)
          for (int di = -1; di <= 1; ++di) {
            const int a = i + di, b = j + dj, c = k + dk;
            if (a < 0 || b < 0 || c < 0 || a >= nx || b >= ny || c >= nz) continue;
            const std::size_t r = static_cast<std::size_t>(a) + sy * b + sz * c;
            if (allowed[r] && !out[r]) {
              out[r] = 1;
              next.push_back(r);
            }
          }
    }
    front.swap(next);
  }
  return out;
}

}  // namespace brainmatch::brainmask::detail
