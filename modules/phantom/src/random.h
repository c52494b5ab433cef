#pragma once
// Random numbers: std::mt19937_64 (fully specified by the standard) with our own mappings, so
// the bytes do not depend on the standard library's distributions. One stream per purpose, so
// that e.g. the noise never shifts the anatomy.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include "constants.h"

namespace brainmatch::phantom::detail {

inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

enum class Stream : std::uint64_t { kBody = 1, kDeformation = 2, kBias = 3, kPlacement = 4, kNoise = 5 };

class Rng {
 public:
  Rng(std::uint64_t seed, Stream stream)
      : engine_(splitmix64(seed ^ splitmix64(static_cast<std::uint64_t>(stream)))) {}
  //! Uniform in (0, 1), never 0 or 1.
  double uniform() { return (static_cast<double>(engine_() >> 11) + 0.5) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int below(int n) { return std::min(n - 1, static_cast<int>(uniform() * n)); }
  bool chance(double p) { return uniform() < p; }
  //! Standard normal by Box-Muller (both values used).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double r = std::sqrt(-2.0 * std::log(uniform()));
    const double a = 2.0 * kPi * uniform();
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }
  //! Three draws of `draw` in a fixed order. The arguments of a call (Vector3d(f(), f(), f()))
  //! and the operands of * have no evaluation order in C++: GCC drew z first, clang x, so the
  //! same seed gave other phantoms under clang (found by the clang sanitizer build). The order
  //! GCC used is kept, so the phantoms stay the bytes they were.
  template <class F>
  static Vector3d draw3(F&& draw) {
    const double z = draw();
    const double y = draw();
    const double x = draw();
    return Vector3d(x, y, z);
  }
  //! A value of uniform(a, b) with a random sign, the value drawn first.
  double signed_uniform(double a, double b) {
    const double v = uniform(a, b);
    return chance(0.5) ? v : -v;
  }
  Vector3d unit_vector() {
    for (;;) {
      const Vector3d v = draw3([this] { return normal(); });
      const double n = v.norm();
      if (n > 1e-6) return v / n;
    }
  }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0;
};

}  // namespace brainmatch::phantom::detail
