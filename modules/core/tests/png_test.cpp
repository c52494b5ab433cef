#include "brainmatch/core/png.h"

#include <gtest/gtest.h>
#include <zlib.h>

using namespace brainmatch;

namespace {
std::uint32_t be32(const std::string& s, std::size_t at) {
  return (std::uint32_t(std::uint8_t(s[at])) << 24) | (std::uint32_t(std::uint8_t(s[at + 1])) << 16) |
         (std::uint32_t(std::uint8_t(s[at + 2])) << 8) | std::uint32_t(std::uint8_t(s[at + 3]));
}
}  // namespace

TEST(Png, EncodesDecodablePixels) {
  RgbImage img(3, 2);
  img.set(0, 0, 255, 0, 0);
  img.set(2, 1, 1, 2, 3);
  const std::string png = encode_png(img);
  ASSERT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n"));
  EXPECT_EQ(be32(png, 16), 3u);  // IHDR width
  EXPECT_EQ(be32(png, 20), 2u);  // IHDR height
  // The IDAT chunk follows IHDR (8 + 25 bytes); inflate it and check the pixels.
  const std::size_t idat = 8 + 25;
  ASSERT_EQ(png.substr(idat + 4, 4), "IDAT");
  const std::uint32_t len = be32(png, idat);
  std::string raw(2 * (1 + 9), '\0');
  uLongf raw_len = raw.size();
  ASSERT_EQ(::uncompress(reinterpret_cast<Bytef*>(raw.data()), &raw_len,
                         reinterpret_cast<const Bytef*>(png.data() + idat + 8), len),
            Z_OK);
  EXPECT_EQ(std::uint8_t(raw[1]), 255);
  EXPECT_EQ(std::uint8_t(raw[10 + 1 + 6 + 2]), 3);
}

TEST(Png, SamePixelsSameBytes) {
  RgbImage a(4, 4), b(4, 4);
  a.set(1, 1, 9, 9, 9);
  b.set(1, 1, 9, 9, 9);
  EXPECT_EQ(encode_png(a), encode_png(b));
}
