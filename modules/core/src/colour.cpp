// The label palette (greedy max-min colours) and colour blending.
#include "brainmatch/core/colour.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace brainmatch {
namespace {

// Greedy max-min palette over a 16-level RGB grid with the integer "redmean" distance (exactly
// reproducible: no floating point), avoiding greys, very dark and very light colours.
std::vector<Rgb> build_palette() {
  constexpr int kColours = 128;
  std::vector<Rgb> candidates;
  for (int r = 0; r < 16; ++r) {
    for (int g = 0; g < 16; ++g) {
      for (int b = 0; b < 16; ++b) {
        const int R = r * 17, G = g * 17, B = b * 17;
        const int luma = (299 * R + 587 * G + 114 * B) / 1000;
        const int chroma = std::max({R, G, B}) - std::min({R, G, B});
        if (luma < 45 || luma > 225 || chroma < 60) continue;
        candidates.push_back(
            {static_cast<std::uint8_t>(R), static_cast<std::uint8_t>(G), static_cast<std::uint8_t>(B)});
      }
    }
  }
  const auto distance = [](Rgb p, Rgb q) -> std::int64_t {
    const std::int64_t rm = (p.r + q.r) / 2;
    const std::int64_t dr = p.r - q.r, dg = p.g - q.g, db = p.b - q.b;
    return (512 + rm) * dr * dr + 1024 * dg * dg + (767 - rm) * db * db;
  };
  std::vector<std::int64_t> nearest(candidates.size(), std::numeric_limits<std::int64_t>::max());
  const auto take = [&](Rgb c) {
    for (std::size_t i = 0; i < candidates.size(); ++i)
      nearest[i] = std::min(nearest[i], distance(c, candidates[i]));
  };
  for (const Rgb avoid : {Rgb{255, 255, 255}, Rgb{0, 0, 0}, kUnlabelledColour, Rgb{128, 128, 128}})
    take(avoid);
  std::vector<Rgb> palette;
  for (int n = 0; n < kColours; ++n) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < candidates.size(); ++i) {
      if (nearest[i] > nearest[best]) best = i;  // ties: lowest index
    }
    palette.push_back(candidates[best]);
    take(candidates[best]);
  }
  return palette;
}

}  // namespace

Rgb lerp(Rgb a, Rgb b, double t) {
  t = std::isnan(t) ? 0.0 : std::clamp(t, 0.0, 1.0);
  return {colour_channel(a.r + t * (b.r - a.r)), colour_channel(a.g + t * (b.g - a.g)),
          colour_channel(a.b + t * (b.b - a.b))};
}

Rgb label_colour(int label) {
  if (label == 0) return kUnlabelledColour;
  if (label < 0) return {128, 128, 128};
  static const std::vector<Rgb> palette = build_palette();
  return palette[static_cast<std::size_t>(label - 1) % palette.size()];
}

Rgb viridis(double t) {
  static const double k[9][3] = {{68, 1, 84},    {71, 44, 122},  {59, 81, 139},
                                 {44, 113, 142}, {33, 144, 141}, {39, 173, 129},
                                 {92, 200, 99},  {170, 220, 50}, {253, 231, 37}};
  t = std::isnan(t) ? 0.0 : std::clamp(t, 0.0, 1.0) * 8;
  const int i = std::min(7, static_cast<int>(t));
  const double f = t - i;
  std::uint8_t c[3];
  for (int a = 0; a < 3; ++a) c[a] = static_cast<std::uint8_t>(std::lround(k[i][a] * (1 - f) + k[i + 1][a] * f));
  return {c[0], c[1], c[2]};
}

}  // namespace brainmatch
