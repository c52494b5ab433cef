#pragma once
//! \file Deflate compression (RFC 1951) in the two containers brainmatch writes, through
//! libdeflate: about twice as fast as zlib's deflate at the same level and size (measured on
//! brainmatch's own outputs, see the .cpp).
#include <cstddef>
#include <memory>
#include <optional>
#include <string>

namespace brainmatch {

//! The container around the deflate stream.
enum class DeflateFormat {
  kZlib,  //!< RFC 1950: PNG's IDAT data, GIFTI's GZipBase64Binary arrays
  kGzip,  //!< RFC 1952: .nii.gz (modification time 0, so the bytes depend on the data only)
};

//! `size` bytes at `data`, compressed at `level` (1 fastest .. 12 smallest; 6 compresses about
//! as well as zlib's default) in `format`. Deterministic: the same input and level give the same
//! bytes, on any thread. Throws InvalidInputError for a level outside 1..12 and IoError if the
//! compressor cannot be allocated.
std::string deflate_bytes(const void* data, std::size_t size, int level, DeflateFormat format);

//! The `expected` bytes a zlib stream (RFC 1950, checksum checked) at `data` holds; nothing when
//! the stream is corrupt or holds another number of bytes. Bytes after the stream's end are
//! ignored, as zlib's uncompress() does.
std::optional<std::string> inflate_zlib(const void* data, std::size_t size, std::size_t expected);

//! Inflated bytes in a buffer that is not zeroed first (only what the stream fills is touched).
struct InflatedBytes {
  std::unique_ptr<unsigned char[]> data;
  std::size_t size = 0;
};

//! The bytes of a gzip file (RFC 1952: one member or several one after another) that fills all
//! `size` bytes at `data`, each member's CRC-32 and length checked; nothing when it is not
//! exactly that (corrupt, cut, other bytes after it) or inflates to more than `max_bytes`. For a
//! reader that falls back to streaming with zlib, whose error messages it keeps.
std::optional<InflatedBytes> inflate_gzip(const void* data, std::size_t size, std::size_t max_bytes);

}  // namespace brainmatch
