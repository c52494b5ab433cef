// Every kind of bad input must throw InvalidInputError, one line naming the file and the
// problem; 4-D images need a volume index.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include "brainmatch/volume/io.h"
#include "volume_test_util.h"

namespace brainmatch::volume {
namespace {

namespace fs = std::filesystem;

using test::expect_invalid_input;
using test::index_value;
using test::make_volume;
using test::patch;
using test::read_bytes;
using test::ScratchDir;
using test::write_bytes;

constexpr std::size_t kDim = 40, kDatatype = 70, kPixdim = 76, kData = 352;

Eigen::Matrix4d one_mm() { return Eigen::Matrix4d::Identity(); }

// Deterministic pseudo-random voxels in [0, 1000), which compress poorly.
float noise(int i, int j, int k) {
  std::uint32_t h = static_cast<std::uint32_t>(i) * 73856093u ^ static_cast<std::uint32_t>(j) * 19349663u ^
                    static_cast<std::uint32_t>(k) * 83492791u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return static_cast<float>(h % 100000u) / 100.0f;
}

void expect_read_fails(const fs::path& path, const std::vector<std::string>& phrases,
                       const ReadOptions& o = {}) {
  expect_invalid_input([&] { read_volume(path, o); }, path, phrases);
}

TEST(BadInput, MissingFile) {
  ScratchDir dir;
  expect_read_fails(dir / "no_such_image.nii.gz", {"no such file"});
  expect_read_fails(dir / "no_such_image.nrrd", {"no such file"});
}

TEST(BadInput, TextFileNamedNiftiIsNotAnImage) {
  ScratchDir dir;
  std::string text;
  while (text.size() < 1000) text += "This is a text file, not a NIfTI image.\n";
  write_bytes(dir / "x.nii.gz", text);
  expect_read_fails(dir / "x.nii.gz", {"not a NIfTI image"});
  write_bytes(dir / "short.nii", "hello\n");
  expect_read_fails(dir / "short.nii", {"too short to be a NIfTI file"});
}

TEST(BadInput, RandomBytesFileIsNotAnImage) {
  ScratchDir dir;
  std::string bytes(4096, '\0');
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    bytes[i] = static_cast<char>(static_cast<int>(noise(static_cast<int>(i), 1, 2)) & 0xff);
  }
  write_bytes(dir / "x.dat", bytes);
  expect_read_fails(dir / "x.dat", {"is not an image brainmatch can read"});
}

TEST(BadInput, TruncatedGzipIsRefused) {
  ScratchDir dir;
  write_nifti(dir / "t.nii.gz", make_volume({24, 24, 24}, one_mm(), noise));
  std::string bytes = read_bytes(dir / "t.nii.gz");
  ASSERT_GT(bytes.size(), 20000u) << "noise must not compress much";
  bytes.resize(bytes.size() / 2);  // the header is in the first few hundred bytes
  write_bytes(dir / "t.nii.gz", bytes);
  expect_read_fails(dir / "t.nii.gz", {"truncated"});
}

TEST(BadInput, CorruptGzipIsRefused) {
  ScratchDir dir;
  write_nifti(dir / "c.nii.gz", make_volume({24, 24, 24}, one_mm(), noise));
  std::string bytes = read_bytes(dir / "c.nii.gz");
  for (std::size_t i = bytes.size() / 2; i < bytes.size() / 2 + 16; ++i)
    bytes[i] = static_cast<char>(~bytes[i]);
  write_bytes(dir / "c.nii.gz", bytes);
  expect_read_fails(dir / "c.nii.gz", {"corrupt"});
}

TEST(BadInput, TwoDImageIsRefused) {
  ScratchDir dir;
  write_nifti(dir / "slice.nii.gz", make_volume({8, 8, 1}, one_mm(), index_value));
  expect_read_fails(dir / "slice.nii.gz", {"2-D", "8x8"});
}

// A 4-D file with 3 volumes; volume v holds index_value + 1000 v.
fs::path four_d_file(const ScratchDir& dir) {
  const Volume v = make_volume({4, 3, 2}, one_mm(), index_value);
  NiftiHeaderOptions h;
  h.extra_volumes = 3;
  write_nifti_with_header(dir / "4d.nii", v, NiftiType::kFloat32, h);
  std::string bytes = read_bytes(dir / "4d.nii");
  EXPECT_EQ(bytes.size(), kData + 3 * 4 * 24u);
  for (std::size_t vol = 0; vol < 3; ++vol)
    for (std::size_t q = 0; q < 24; ++q)
      patch<float>(bytes, kData + 4 * (24 * vol + q), v.voxels[q] + 1000.0f * static_cast<float>(vol));
  write_bytes(dir / "4d.nii", bytes);
  return dir / "4d.nii";
}

TEST(BadInput, FourDWithoutVolumeIndexIsRefused) {
  ScratchDir dir;
  const fs::path path = four_d_file(dir);
  expect_read_fails(path, {"3 volumes", "--volume"});
  ReadOptions o;
  o.volume_index = 5;
  expect_read_fails(path, {"--volume 5 is out of range", "3 volumes"}, o);
}

TEST(FourD, VolumeIndexReadsThatVolume) {
  ScratchDir dir;
  const fs::path path = four_d_file(dir);
  for (int vol : {0, 1, 2}) {
    ReadOptions o;
    o.volume_index = vol;
    VolumeInfo info;
    const Volume v = read_volume(path, o, &info);
    EXPECT_EQ(info.volumes_in_file, 3);
    ASSERT_EQ(v.geometry.size, (std::array<int, 3>{4, 3, 2}));
    for (int k = 0; k < 2; ++k)
      for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 4; ++i)
          EXPECT_EQ(v.at(i, j, k), index_value(i, j, k) + 1000.0f * static_cast<float>(vol));
  }
}

TEST(BadInput, ConstantImageIsRefused) {
  ScratchDir dir;
  write_nifti(dir / "const.nii.gz", make_volume({6, 6, 6}, one_mm(), [](int, int, int) { return 7.0f; }));
  expect_read_fails(dir / "const.nii.gz", {"same value", "constant"});
  write_nifti(dir / "zero.nii.gz", make_volume({6, 6, 6}, one_mm(), [](int, int, int) { return 0.0f; }));
  expect_read_fails(dir / "zero.nii.gz", {"same value"});
}

TEST(BadInput, EmptyImageIsRefused) {
  ScratchDir dir;
  write_nifti(dir / "empty.nii.gz", make_volume({0, 5, 5}, one_mm(), index_value));
  expect_read_fails(dir / "empty.nii.gz", {"invalid size 0", "empty"});
}

TEST(BadInput, NanVoxelIsRefused) {
  ScratchDir dir;
  Volume v = make_volume({6, 6, 6}, one_mm(), index_value);
  v.at(2, 3, 4) = std::numeric_limits<float>::quiet_NaN();
  write_nifti(dir / "nan.nii.gz", v);
  expect_read_fails(dir / "nan.nii.gz", {"1 voxels are NaN or infinite"});
}

TEST(BadInput, InfVoxelIsRefused) {
  ScratchDir dir;
  Volume v = make_volume({6, 6, 6}, one_mm(), index_value);
  v.at(1, 1, 1) = std::numeric_limits<float>::infinity();
  v.at(4, 1, 1) = -std::numeric_limits<float>::infinity();
  write_nifti(dir / "inf.nii.gz", v);
  expect_read_fails(dir / "inf.nii.gz", {"2 voxels are NaN or infinite"});
}

TEST(BadInput, ZeroSpacingIsRefused) {
  ScratchDir dir;
  write_nifti(dir / "z.nii", make_volume({6, 6, 6}, one_mm(), index_value));
  std::string bytes = read_bytes(dir / "z.nii");
  patch<float>(bytes, kPixdim + 4 * 2, 0.0f);  // pixdim[2]
  write_bytes(dir / "z.nii", bytes);
  expect_read_fails(dir / "z.nii", {"pixdim[2]=0", "not positive"});
}

TEST(BadInput, NegativeSpacingIsRefused) {
  ScratchDir dir;
  NiftiHeaderOptions h;
  h.pixdim_override = {0.0f, 0.0f, -1.5f};
  write_nifti_with_header(dir / "neg.nii.gz", make_volume({6, 6, 6}, one_mm(), index_value),
                          NiftiType::kFloat32, h);
  expect_read_fails(dir / "neg.nii.gz", {"pixdim[3]=-1.5", "not positive"});
}

TEST(BadInput, SizeBeyondMemoryBudgetIsRefusedBeforeReadingData) {
  ScratchDir dir;
  write_nifti(dir / "small.nii", make_volume({4, 4, 4}, one_mm(), index_value));
  std::string bytes = read_bytes(dir / "small.nii");
  // The header claims 3000^3 float voxels (100 GB); the file holds 64.
  for (std::size_t a = 1; a <= 3; ++a) patch<std::int16_t>(bytes, kDim + 2 * a, 3000);
  write_bytes(dir / "huge.nii", bytes);
  test::write_gzip(dir / "huge.nii.gz", bytes);
  ReadOptions o;
  o.max_memory_gb = 1.0;
  expect_read_fails(dir / "huge.nii", {"3000x3000x3000", "memory budget", "--max-memory-gb"}, o);
  expect_read_fails(dir / "huge.nii.gz", {"3000x3000x3000", "memory budget"}, o);

  // The budget is checked before the data are read: a header claiming 64^3 voxels (1 MiB)
  // over a budget of 0.5 MiB fails on the budget; within the budget it fails as truncated.
  for (std::size_t a = 1; a <= 3; ++a) patch<std::int16_t>(bytes, kDim + 2 * a, 64);
  write_bytes(dir / "claims64.nii", bytes);
  o.max_memory_gb = 0.5 / 1024.0;
  expect_read_fails(dir / "claims64.nii", {"memory budget"}, o);
  o.max_memory_gb = 1.0;
  expect_read_fails(dir / "claims64.nii", {"truncated"}, o);
}

TEST(BadInput, UnsupportedDatatypeIsRefused) {
  ScratchDir dir;
  write_nifti(dir / "dt.nii", make_volume({4, 4, 4}, one_mm(), index_value));
  std::string bytes = read_bytes(dir / "dt.nii");
  patch<std::int16_t>(bytes, kDatatype, 32);  // complex64
  write_bytes(dir / "dt.nii", bytes);
  expect_read_fails(dir / "dt.nii", {"unsupported NIfTI datatype 32"});
}

// Found by the NIfTI fuzzer (fuzz/nifti_fuzz.cpp): a damaged sform_code was taken as "sform
// set", and NIfTI-2 srow values near 1e238 gave a matrix whose determinant is not finite.
TEST(BadInput, DamagedTransformCodeIsRefused) {
  ScratchDir dir;
  write_nifti(dir / "c.nii", make_volume({4, 4, 4}, one_mm(), index_value));
  std::string bytes = read_bytes(dir / "c.nii");
  patch<std::int16_t>(bytes, 254, 9);  // sform_code
  write_bytes(dir / "c.nii", bytes);
  expect_read_fails(dir / "c.nii", {"sform_code 9", "not a NIfTI transform code"});
}

// Found by the NIfTI fuzzer: dim[4..7] of 2^31 - 1 each (NIfTI-2) overflowed their product.
TEST(BadInput, AbsurdVolumeCountIsRefused) {
  ScratchDir dir;
  write_nifti(dir / "v.nii", make_volume({4, 4, 4}, one_mm(), index_value));
  std::string bytes = read_bytes(dir / "v.nii");
  patch<std::int16_t>(bytes, kDim, 7);
  for (std::size_t a = 4; a <= 7; ++a) patch<std::int16_t>(bytes, kDim + 2 * a, 32767);
  write_bytes(dir / "v.nii", bytes);
  expect_read_fails(dir / "v.nii", {"dim[4..7] claim", "the header is corrupt"});
}

TEST(BadInput, AbsurdVoxelSpacingFromTheSformIsRefused) {
  ScratchDir dir;
  write_nifti(dir / "s.nii", make_volume({4, 4, 4}, one_mm(), index_value));
  std::string bytes = read_bytes(dir / "s.nii");
  patch<float>(bytes, 280, 1e30f);  // srow_x[0]
  write_bytes(dir / "s.nii", bytes);
  expect_read_fails(dir / "s.nii", {"voxel spacing", "outside 0.001-1000 mm"});
  patch<float>(bytes, 280, 1e-5f);
  write_bytes(dir / "s.nii", bytes);
  expect_read_fails(dir / "s.nii", {"voxel spacing", "outside 0.001-1000 mm"});
}

TEST(BadInput, HeaderWithBadMagicIsRefused) {
  ScratchDir dir;
  write_nifti(dir / "m.nii", make_volume({4, 4, 4}, one_mm(), index_value));
  std::string bytes = read_bytes(dir / "m.nii");
  bytes[345] = 'i';  // "ni1": a .hdr/.img pair header
  write_bytes(dir / "m.nii", bytes);
  expect_read_fails(dir / "m.nii", {"bad magic"});
}

// A small valid plain NIfTI-1 file's bytes, to damage.
std::string small_nifti(const ScratchDir& dir) {
  write_nifti(dir / "small.nii", make_volume({4, 4, 4}, one_mm(), index_value));
  return read_bytes(dir / "small.nii");
}

TEST(BadInput, VoxOffsetThatIsNotAByteOffsetPastTheHeaderIsRefused) {
  ScratchDir dir;
  const std::string good = small_nifti(dir);
  for (const float offset : {1e30f, std::numeric_limits<float>::quiet_NaN(), -352.0f, 100.0f, 352.5f}) {
    std::string bytes = good;
    patch<float>(bytes, 108, offset);
    write_bytes(dir / "offset.nii", bytes);
    expect_read_fails(dir / "offset.nii", {"vox_offset"});
  }
}

TEST(BadInput, BitpixDisagreeingWithDatatypeIsRefused) {
  ScratchDir dir;
  std::string bytes = small_nifti(dir);
  patch<std::int16_t>(bytes, 72, 8);  // float32 data, 8 bits a voxel
  write_bytes(dir / "bitpix.nii", bytes);
  expect_read_fails(dir / "bitpix.nii", {"bitpix 8", "datatype 16"});
}

TEST(BadInput, QformQuaternionLongerThanOneIsRefused) {
  ScratchDir dir;
  std::string bytes = small_nifti(dir);
  patch<std::int16_t>(bytes, 254, 0);  // no sform: the qform is used
  for (std::size_t at : {256u, 260u, 264u}) patch<float>(bytes, at, 1.0f);
  write_bytes(dir / "quatern.nii", bytes);
  expect_read_fails(dir / "quatern.nii", {"quaternion", "not a rotation"});
}

TEST(BadInput, GzipWithoutItsTrailerIsRefused) {
  ScratchDir dir;
  const std::string bytes = small_nifti(dir);
  test::write_gzip(dir / "whole.nii.gz", bytes);
  std::string gz = read_bytes(dir / "whole.nii.gz");
  gz.resize(gz.size() - 8);  // CRC-32 and length
  write_bytes(dir / "no_trailer.nii.gz", gz);
  expect_read_fails(dir / "no_trailer.nii.gz", {"trailer"});
}

TEST(BadInput, MoreDataThanTheHeaderDescribesIsRefused) {
  ScratchDir dir;
  const std::string bytes = small_nifti(dir) + std::string(256, '\0');
  write_bytes(dir / "long.nii", bytes);
  expect_read_fails(dir / "long.nii", {"more data", "4x4x4"});
  test::write_gzip(dir / "long.nii.gz", bytes);
  expect_read_fails(dir / "long.nii.gz", {"more data"});
}

TEST(BadInput, VolumeIndexOfAThreeDImageIsRefused) {
  ScratchDir dir;
  small_nifti(dir);
  ReadOptions o;
  o.volume_index = 5;
  expect_read_fails(dir / "small.nii", {"--volume 5", "one 3-D volume"}, o);
  o.volume_index = 0;
  EXPECT_NO_THROW(read_volume(dir / "small.nii", o));
}

TEST(BadInput, NamedPipeIsRefusedWithoutBlocking) {
  ScratchDir dir;
  ASSERT_EQ(::mkfifo((dir / "pipe.nii.gz").c_str(), 0600), 0);
  expect_read_fails(dir / "pipe.nii.gz", {"not a regular file"});
}

TEST(BadInput, FolderWithoutDicomIsRefused) {
  ScratchDir dir;
  fs::create_directories(dir / "empty_folder");
  write_bytes(dir / "empty_folder" / "notes.txt", "no images here\n");
  expect_read_fails(dir / "empty_folder", {"without DICOM images"});
}

TEST(BadInput, InvalidReadOptionsAreRefused) {
  ReadOptions o;
  o.volume_index = -2;
  EXPECT_THROW(o.validate(), InvalidInputError);
  o = ReadOptions{};
  o.max_memory_gb = 0;
  EXPECT_THROW(o.validate(), InvalidInputError);
  o.max_memory_gb = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(o.validate(), InvalidInputError);
}

}  // namespace
}  // namespace brainmatch::volume
