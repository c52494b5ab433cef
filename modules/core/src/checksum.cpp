#include "brainmatch/core/checksum.h"

#include <zlib.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <vector>

#include "brainmatch/core/error.h"

namespace brainmatch {

namespace fs = std::filesystem;

namespace {

std::uint32_t update(std::uint32_t crc, const char* data, std::size_t n) {
  return static_cast<std::uint32_t>(
      crc32(static_cast<uLong>(crc), reinterpret_cast<const Bytef*>(data), static_cast<uInt>(n)));
}

void digest_file(const fs::path& p, FileDigest* d) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw InvalidInputError(p.string() + ": cannot be read; check the path and its permissions");
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const auto n = in.gcount();
    if (n <= 0) break;
    d->crc32 = update(d->crc32, buf.data(), static_cast<std::size_t>(n));
    d->bytes += n;
  }
}

}  // namespace

std::string FileDigest::hex() const {
  char s[16];
  std::snprintf(s, sizeof s, "%08lx", static_cast<unsigned long>(crc32));
  return s;
}

FileDigest digest_path(const fs::path& path) {
  FileDigest d;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(path, ec))
      if (e.is_regular_file()) files.push_back(e.path());
    if (ec) throw InvalidInputError(path.string() + ": cannot list the folder (" + ec.message() + ")");
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      const std::string rel = fs::relative(f, path).generic_string();
      d.crc32 = update(d.crc32, rel.data(), rel.size());
      digest_file(f, &d);
    }
    return d;
  }
  digest_file(path, &d);
  return d;
}

std::string crc32_hex(const std::string& bytes) {
  FileDigest d;
  d.crc32 = update(0, bytes.data(), bytes.size());
  return d.hex();
}

}  // namespace brainmatch
