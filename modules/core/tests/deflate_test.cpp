#include "brainmatch/core/deflate.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdint>
#include <string>

#include "brainmatch/core/error.h"

using namespace brainmatch;

namespace {
// Bytes with some structure (compressible) and some noise, as the project's arrays have.
std::string sample(std::size_t n) {
  std::string s(n, '\0');
  std::uint32_t x = 12345;
  for (std::size_t i = 0; i < n; ++i) {
    x = x * 1664525u + 1013904223u;
    s[i] = static_cast<char>((i / 64) % 7 == 0 ? (x >> 24) : (i % 13));
  }
  return s;
}

// Inflates with zlib itself (windowBits 15: zlib container, 15 + 16: gzip container).
std::string zlib_inflate(const std::string& in, int window_bits, std::size_t expected) {
  z_stream zs{};
  EXPECT_EQ(::inflateInit2(&zs, window_bits), Z_OK);
  std::string out(expected + 16, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  zs.avail_in = static_cast<uInt>(in.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  const int rc = ::inflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  ::inflateEnd(&zs);
  EXPECT_EQ(rc, Z_STREAM_END);
  return out;
}
}  // namespace

TEST(Deflate, ZlibAndGzipStreamsInflateWithZlibToTheInput) {
  const std::string in = sample(300000);
  for (int level : {1, 6, 12}) {
    const std::string z = deflate_bytes(in.data(), in.size(), level, DeflateFormat::kZlib);
    EXPECT_LT(z.size(), in.size());
    EXPECT_EQ(zlib_inflate(z, 15, in.size()), in) << "level " << level;
    const std::string g = deflate_bytes(in.data(), in.size(), level, DeflateFormat::kGzip);
    EXPECT_EQ(zlib_inflate(g, 15 + 16, in.size()), in) << "level " << level;
  }
}

TEST(Deflate, GzipHeaderHasNoTimeStampSoBytesDependOnDataOnly) {
  const std::string in = sample(5000);
  const std::string a = deflate_bytes(in.data(), in.size(), 6, DeflateFormat::kGzip);
  const std::string b = deflate_bytes(in.data(), in.size(), 6, DeflateFormat::kGzip);
  EXPECT_EQ(a, b);
  ASSERT_GE(a.size(), 18u);
  EXPECT_EQ(static_cast<unsigned char>(a[0]), 0x1f);
  EXPECT_EQ(static_cast<unsigned char>(a[1]), 0x8b);
  EXPECT_EQ(a.substr(4, 4), std::string(4, '\0'));  // MTIME
}

TEST(Deflate, EmptyInputGivesAValidStream) {
  const std::string z = deflate_bytes(nullptr, 0, 6, DeflateFormat::kZlib);
  EXPECT_EQ(zlib_inflate(z, 15, 0), "");
  const std::optional<std::string> back = inflate_zlib(z.data(), z.size(), 0);
  ASSERT_TRUE(back.has_value());
  EXPECT_TRUE(back->empty());
}

TEST(Deflate, RefusesLevelsOutsideTheScale) {
  const char c = 'x';
  EXPECT_THROW(deflate_bytes(&c, 1, 0, DeflateFormat::kZlib), InvalidInputError);
  EXPECT_THROW(deflate_bytes(&c, 1, 13, DeflateFormat::kGzip), InvalidInputError);
}

TEST(Deflate, InflatesZlibsOwnStreamAndRejectsWrongSizeOrCorruption) {
  const std::string in = sample(100000);
  uLongf n = ::compressBound(static_cast<uLong>(in.size()));
  std::string z(n, '\0');
  ASSERT_EQ(::compress2(reinterpret_cast<Bytef*>(z.data()), &n, reinterpret_cast<const Bytef*>(in.data()),
                        static_cast<uLong>(in.size()), 9),
            Z_OK);
  z.resize(n);
  const std::optional<std::string> back = inflate_zlib(z.data(), z.size(), in.size());
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(*back, in);
  EXPECT_FALSE(inflate_zlib(z.data(), z.size(), in.size() - 1).has_value());  // holds more
  EXPECT_FALSE(inflate_zlib(z.data(), z.size(), in.size() + 1).has_value());  // holds fewer
  EXPECT_FALSE(inflate_zlib(z.data(), z.size() / 2, in.size()).has_value());  // cut short
  std::string bad = z;
  bad[bad.size() - 1] = static_cast<char>(bad[bad.size() - 1] ^ 0x5a);  // Adler-32 trailer
  EXPECT_FALSE(inflate_zlib(bad.data(), bad.size(), in.size()).has_value());
}
