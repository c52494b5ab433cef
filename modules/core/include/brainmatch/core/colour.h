#pragma once
//! \file The project's one colour type and its one label palette: QC pictures, LUTs, GIFTI
//! label tables and curvature classes all use `Rgb`, and every label without a colour of its
//! own gets label_colour().
#include <cstdint>

namespace brainmatch {

//! An 8-bit RGB colour.
struct Rgb {
  std::uint8_t r = 0;
  std::uint8_t g = 0;
  std::uint8_t b = 0;
  friend bool operator==(const Rgb& a, const Rgb& c) { return a.r == c.r && a.g == c.g && a.b == c.b; }
  friend bool operator!=(const Rgb& a, const Rgb& c) { return !(a == c); }
};

//! label_colour(0): light grey, also what a picture shows where a mesh has no colours.
inline constexpr Rgb kUnlabelledColour{210, 210, 210};

//! clamp(lround(v), 0, 255) without the library call (it showed in profiles of the QC
//! pictures): rounds halves away from zero like lround; v - floor(v) is exact in this range.
//! NaN gives 0.
inline std::uint8_t colour_channel(double v) {
  if (!(v > 0)) return 0;  // also NaN
  if (v >= 255) return 255;
  auto i = static_cast<int>(v);
  if (v - i >= 0.5) ++i;
  return static_cast<std::uint8_t>(i);
}

//! Linear blend a + t (b - a), t clamped to [0, 1], each channel rounded to nearest.
Rgb lerp(Rgb a, Rgb b, double t);

//! Viridis (from its published control points, linear between them), t clamped to [0, 1]: 0
//! dark violet, 1 yellow. The colour scale of continuous QC figures (similarity, confidence).
Rgb viridis(double t);

//! Deterministic categorical palette: label 0 is light grey (unlabelled), negative labels
//! mid grey, labels 1..128 get 128 well-separated colours (greedy max-min colour distance, away
//! from white, black and grey), larger labels repeat them cyclically. Same id, same colour.
Rgb label_colour(int label);

}  // namespace brainmatch
