#include "brainmatch/core/deflate.h"

#include <libdeflate.h>

#include <algorithm>
#include <memory>

#include "brainmatch/core/error.h"

// Why libdeflate: zlib's deflate was 11 % of a transfer's CPU time (perf, OASIS-02). On the
// transfer's own outputs (median of 3, 2-core VM) libdeflate took, against zlib at the same
// level: a 3.5 MB QC picture (level 6) 14.6 against 32.2 ms, 0.6 % smaller; a 42 MB float
// NIfTI (level 6) 78 against 165 ms, 1.2 % larger; a 21 MB label NIfTI (level 6) 44 against
// 91 ms, 1.3 % larger; a 3.6 MB GIFTI coordinate array (level 1) 20 against 49 ms, 2.6 % larger.
// It compresses a whole buffer in one call, which is how every caller here has its data.

namespace brainmatch {

std::string deflate_bytes(const void* data, std::size_t size, int level, DeflateFormat format) {
  if (level < 1 || level > 12) throw InvalidInputError("deflate: compression level must lie in 1..12");
  const std::unique_ptr<libdeflate_compressor, void (*)(libdeflate_compressor*)> c(
      libdeflate_alloc_compressor(level), libdeflate_free_compressor);
  if (!c) throw IoError("deflate: cannot allocate a compressor (out of memory)");
  const bool gzip = format == DeflateFormat::kGzip;
  const std::size_t bound =
      gzip ? libdeflate_gzip_compress_bound(c.get(), size) : libdeflate_zlib_compress_bound(c.get(), size);
  std::string out(bound, '\0');
  const std::size_t n = gzip ? libdeflate_gzip_compress(c.get(), data, size, out.data(), out.size())
                             : libdeflate_zlib_compress(c.get(), data, size, out.data(), out.size());
  // The bound is libdeflate's worst case for this size, so a result of 0 cannot happen.
  if (n == 0) throw IoError("deflate: compressed data exceeded its bound");
  out.resize(n);
  return out;
}

std::optional<std::string> inflate_zlib(const void* data, std::size_t size, std::size_t expected) {
  const std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> d(
      libdeflate_alloc_decompressor(), libdeflate_free_decompressor);
  if (!d) throw IoError("inflate: cannot allocate a decompressor (out of memory)");
  std::string out(expected, '\0');
  // A null actual size asks for exactly `expected` bytes: fewer is LIBDEFLATE_SHORT_OUTPUT.
  if (libdeflate_zlib_decompress(d.get(), data, size, out.data(), out.size(), nullptr) !=
      LIBDEFLATE_SUCCESS) {
    return std::nullopt;
  }
  return out;
}

std::optional<InflatedBytes> inflate_gzip(const void* data, std::size_t size, std::size_t max_bytes) {
  const auto* in = static_cast<const unsigned char*>(data);
  if (size < 18 || in[0] != 0x1f || in[1] != 0x8b) return std::nullopt;
  const std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> d(
      libdeflate_alloc_decompressor(), libdeflate_free_decompressor);
  if (!d) throw IoError("inflate: cannot allocate a decompressor (out of memory)");
  InflatedBytes out;
  out.data.reset(new unsigned char[std::max<std::size_t>(max_bytes, 1)]);
  std::size_t used = 0;
  while (used < size) {  // member after member, each into the room left
    std::size_t in_used = 0, out_used = 0;
    if (libdeflate_gzip_decompress_ex(d.get(), in + used, size - used, out.data.get() + out.size,
                                      max_bytes - out.size, &in_used, &out_used) != LIBDEFLATE_SUCCESS ||
        in_used == 0) {
      return std::nullopt;
    }
    used += in_used;
    out.size += out_used;
  }
  return out;
}

}  // namespace brainmatch
