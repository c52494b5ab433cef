// libFuzzer target: the NIfTI-1/2 header and data reader (read_volume on a .nii / .nii.gz).
// The first byte chooses the container: odd writes the rest gzip-compressed (so header and
// data faults are also met inside a valid gzip stream), even writes it as is (zlib reads a
// gzip stream transparently, so mutated gzip framing is exercised there).
#include <zlib.h>

#include <cmath>
#include <vector>

#include "brainmatch/volume/io.h"
#include "fuzz_support.h"

using namespace brainmatch;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool compress = (data[0] & 1) != 0;
  const std::filesystem::path path = fuzz::scratch() / (compress ? "input.nii.gz" : "input.nii");
  if (compress) {
    uLongf bound = compressBound(static_cast<uLong>(size - 1)) + 32;
    std::vector<Bytef> out(bound);
    z_stream z{};
    deflateInit2(&z, 1, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY);
    z.next_in = const_cast<Bytef*>(data + 1);
    z.avail_in = static_cast<uInt>(size - 1);
    z.next_out = out.data();
    z.avail_out = static_cast<uInt>(out.size());
    deflate(&z, Z_FINISH);
    const std::size_t n = z.total_out;
    deflateEnd(&z);
    fuzz::write_file(path, out.data(), n);
  } else {
    fuzz::write_file(path, data + 1, size - 1);
  }
  volume::ReadOptions options;
  options.max_memory_gb = 0.25;  // within the fuzzer's -malloc_limit_mb (scripts/fuzz)
  fuzz::expect_clean(path.string(), [&] {
    volume::Volume v = volume::read_volume(path, options);
    const auto& s = v.geometry.size;
    fuzz::require(s[0] > 0 && s[1] > 0 && s[2] > 0, "a read volume has a positive size");
    fuzz::require(v.voxels.size() == v.geometry.voxel_count(), "voxels match the size");
    fuzz::require(v.geometry.voxel_to_ras.allFinite(), "the voxel-to-world matrix is finite");
    fuzz::require(std::abs(v.geometry.voxel_to_ras.topLeftCorner<3, 3>().determinant()) > 0,
                  "the voxel-to-world matrix is invertible");
    for (float x : v.voxels) fuzz::require(std::isfinite(x), "every voxel is finite");
  });
  return 0;
}
