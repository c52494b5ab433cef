#pragma once
//! \file Minimal PNG encoder (8-bit RGB) for quality-control pictures.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace brainmatch {

//! An 8-bit RGB picture, row-major, top row first.
struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;  //!< width * height * 3 bytes

  RgbImage() = default;
  RgbImage(int w, int h) : width(w), height(h), pixels(static_cast<std::size_t>(w) * h * 3, 0) {}
  void set(int x, int y, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    if (x < 0 || y < 0 || x >= width || y >= height) return;
    const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 3;
    pixels[i] = r;
    pixels[i + 1] = g;
    pixels[i + 2] = b;
  }
};

//! Encodes an image as PNG bytes (deterministic: same pixels, same bytes).
std::string encode_png(const RgbImage& image);

//! Encodes and writes atomically.
void write_png(const std::filesystem::path& path, const RgbImage& image);

}  // namespace brainmatch
