#pragma once
//! \file CRC-32 checksums of files and folders, for manifests and completion markers.
#include <cstdint>
#include <filesystem>
#include <string>

namespace brainmatch {

//! Size and CRC-32 (zlib's polynomial) of a file's bytes, or of a folder's regular files
//! taken in sorted path order (a DICOM series), each file's relative path included.
struct FileDigest {
  long long bytes = 0;
  std::uint32_t crc32 = 0;
  std::string hex() const;  //!< 8 lower-case hex digits
};

//! Throws InvalidInputError naming the path when it cannot be read.
FileDigest digest_path(const std::filesystem::path& path);

//! CRC-32 of a string, as 8 lower-case hex digits.
std::string crc32_hex(const std::string& bytes);

}  // namespace brainmatch
