// NIfTI reading and writing: world-transform precedence (nibabel's), geometry round trips,
// NIfTI-2, byte order, data types and intensity scaling.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>

#include "brainmatch/volume/io.h"
#include "volume_test_util.h"

namespace brainmatch::volume {
namespace {

namespace fs = std::filesystem;

using test::index_value;
using test::make_volume;
using test::patch;
using test::read_bytes;
using test::ScratchDir;
using test::write_bytes;

// NIfTI-1 header offsets.
constexpr std::size_t kPixdim = 76, kSlope = 112, kInter = 116, kQformCode = 252, kSformCode = 254,
                      kSrow = 280, kData = 352;

void expect_affine_near(const Eigen::Matrix4d& actual, const Eigen::Matrix4d& expected, double tol) {
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      EXPECT_NEAR(actual(r, c), expected(r, c), tol) << "element (" << r << ", " << c << ")\nactual\n"
                                                     << actual << "\nexpected\n"
                                                     << expected;
}

void expect_index_values(const Volume& v, float scale = 1.0f, float offset = 0.0f) {
  for (int k = 0; k < v.geometry.size[2]; ++k)
    for (int j = 0; j < v.geometry.size[1]; ++j)
      for (int i = 0; i < v.geometry.size[0]; ++i)
        ASSERT_EQ(v.at(i, j, k), index_value(i, j, k) * scale + offset) << i << "," << j << "," << k;
}

Eigen::Matrix4d diagonal_affine(double sx, double sy, double sz, const Eigen::Vector3d& origin) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 0) = sx;
  m(1, 1) = sy;
  m(2, 2) = sz;
  m.topRightCorner<3, 1>() = origin;
  return m;
}

TEST(NiftiIo, SformOnlyFileUsesSform) {
  ScratchDir dir;
  const Volume in = make_volume({4, 3, 2}, test::oblique_flipped_affine(), index_value);
  NiftiHeaderOptions h;
  h.sform_code = 2;  // aligned
  h.qform_code = 0;
  h.fill_qform = false;
  write_nifti_with_header(dir / "s.nii", in, NiftiType::kFloat32, h);
  VolumeInfo info;
  const Volume out = read_volume(dir / "s.nii", {}, &info);
  EXPECT_EQ(info.world_transform, "sform");
  EXPECT_EQ(info.format, "nifti1");
  expect_affine_near(out.geometry.voxel_to_ras, in.geometry.voxel_to_ras, 1e-5);
  expect_index_values(out);
}

TEST(NiftiIo, QformOnlyFileUsesQform) {
  ScratchDir dir;
  // Oblique, anisotropic and with negative determinant: the qform needs qfac = -1.
  const Volume in = make_volume({4, 3, 2}, test::oblique_flipped_affine(), index_value);
  NiftiHeaderOptions h;
  h.sform_code = 0;
  h.fill_sform = false;
  h.qform_code = 1;
  write_nifti_with_header(dir / "q.nii.gz", in, NiftiType::kFloat32, h);
  VolumeInfo info;
  const Volume out = read_volume(dir / "q.nii.gz", {}, &info);
  EXPECT_EQ(info.world_transform, "qform");
  expect_affine_near(out.geometry.voxel_to_ras, in.geometry.voxel_to_ras, 1e-4);
  EXPECT_TRUE(out.geometry.flips_handedness());
  expect_index_values(out);
}

TEST(NiftiIo, SformWinsOverQformLikeNibabel) {
  ScratchDir dir;
  const Eigen::Matrix4d a = test::oblique_flipped_affine();
  const Volume in = make_volume({4, 3, 2}, a, index_value);
  write_nifti(dir / "both.nii", in);  // qform and sform both code 1, both = a
  std::string bytes = read_bytes(dir / "both.nii");
  ASSERT_EQ(bytes.size(), kData + 4 * 24u);
  // Replace the sform by a different, axis-aligned map b; the qform still says a.
  const Eigen::Matrix4d b = diagonal_affine(2, 3, 4, {1, 2, 3});
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) patch<float>(bytes, kSrow + 16 * r + 4 * c, static_cast<float>(b(r, c)));
  write_bytes(dir / "both.nii", bytes);

  VolumeInfo info;
  Volume out = read_volume(dir / "both.nii", {}, &info);
  EXPECT_EQ(info.world_transform, "sform");
  expect_affine_near(out.geometry.voxel_to_ras, b, 1e-6);

  // sform_code 0: the (still filled) sform is ignored and the qform is used.
  patch<short>(bytes, kSformCode, 0);
  write_bytes(dir / "both.nii", bytes);
  out = read_volume(dir / "both.nii", {}, &info);
  EXPECT_EQ(info.world_transform, "qform");
  expect_affine_near(out.geometry.voxel_to_ras, a, 1e-4);
}

TEST(NiftiIo, NoTransformFallsBackToPixdimLikeNibabel) {
  ScratchDir dir;
  const Volume in = make_volume({5, 6, 7}, diagonal_affine(1.5, 2, 3, {7, 8, 9}), index_value);
  NiftiHeaderOptions h;
  h.sform_code = 0;
  h.qform_code = 0;
  h.fill_sform = false;
  h.fill_qform = false;
  write_nifti_with_header(dir / "p.nii", in, NiftiType::kFloat32, h);
  VolumeInfo info;
  const Volume out = read_volume(dir / "p.nii", {}, &info);
  EXPECT_EQ(info.world_transform, "pixdim");
  // nibabel's get_base_affine: diag(-zx, zy, zz), the centre voxel at the world origin.
  const Eigen::Matrix4d expected =
      diagonal_affine(-1.5, 2, 3, {(5 - 1) / 2.0 * 1.5, -(6 - 1) / 2.0 * 2, -(7 - 1) / 2.0 * 3});
  expect_affine_near(out.geometry.voxel_to_ras, expected, 1e-6);
  expect_index_values(out);
}

TEST(NiftiIo, RoundTripKeepsObliqueAnisotropicGeometry) {
  ScratchDir dir;
  const Eigen::Matrix4d a = test::oblique_flipped_affine();
  ASSERT_LT((a.topLeftCorner<3, 3>().determinant()), 0);
  const Volume in =
      make_volume({6, 5, 4}, a, [](int i, int j, int k) { return 0.25f * index_value(i, j, k) - 3.0f; });
  write_nifti(dir / "rt.nii.gz", in);
  VolumeInfo info;
  const Volume out = read_volume(dir / "rt.nii.gz", {}, &info);
  EXPECT_EQ(info.world_transform, "sform");
  EXPECT_EQ(info.volumes_in_file, 1);
  EXPECT_EQ(out.geometry.size, in.geometry.size);
  expect_affine_near(out.geometry.voxel_to_ras, a, 1e-5);
  EXPECT_TRUE(out.geometry.flips_handedness());
  const Eigen::Vector3d sp = out.geometry.spacing();
  EXPECT_NEAR(sp[0], 0.8, 1e-6);
  EXPECT_NEAR(sp[1], 1.2, 1e-6);
  EXPECT_NEAR(sp[2], 2.5, 1e-6);
  EXPECT_EQ(out.voxels, in.voxels);
  // A world point maps back to its voxel index.
  const Eigen::Vector3d ijk(1.5, 2.0, 3.25);
  EXPECT_LT((out.geometry.to_voxel(in.geometry.to_world(ijk)) - ijk).norm(), 1e-5);
}

TEST(NiftiIo, ShearedSformSurvivesWithoutQform) {
  ScratchDir dir;
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity();
  a.topLeftCorner<3, 3>() << 1.0, 0.3, 0.0, 0.0, 1.0, 0.0, 0.1, 0.0, 2.0;
  a.topRightCorner<3, 1>() << -10, 20, -30;
  const Volume in = make_volume({4, 3, 2}, a, index_value);
  write_nifti(dir / "shear.nii", in);
  const std::string bytes = read_bytes(dir / "shear.nii");
  short qcode = -1;
  std::memcpy(&qcode, bytes.data() + kQformCode, 2);
  EXPECT_EQ(qcode, 0) << "a qform cannot hold shear";
  VolumeInfo info;
  const Volume out = read_volume(dir / "shear.nii", {}, &info);
  EXPECT_EQ(info.world_transform, "sform");
  expect_affine_near(out.geometry.voxel_to_ras, a, 1e-6);
}

TEST(NiftiIo, IntegerTypesRoundTrip) {
  ScratchDir dir;
  const Volume in = make_volume({4, 4, 2}, test::oblique_flipped_affine(), index_value);  // 1..134
  for (NiftiType t : {NiftiType::kUint8, NiftiType::kInt16, NiftiType::kInt32}) {
    const auto path = dir / ("t" + std::to_string(static_cast<int>(t)) + ".nii.gz");
    write_nifti(path, in, t);
    const Volume out = read_volume(path);
    EXPECT_EQ(out.voxels, in.voxels) << path;
  }
}

TEST(NiftiIo, ScaleSlopeApplied) {
  ScratchDir dir;
  const Volume in = make_volume({4, 3, 2}, test::oblique_flipped_affine(), index_value);
  write_nifti(dir / "scl.nii", in, NiftiType::kInt16);
  std::string bytes = read_bytes(dir / "scl.nii");
  patch<float>(bytes, kSlope, 0.5f);
  patch<float>(bytes, kInter, -10.0f);
  write_bytes(dir / "scl.nii", bytes);
  expect_index_values(read_volume(dir / "scl.nii"), 0.5f, -10.0f);

  // scl_slope = 0 means "no scaling" (NIfTI-1 standard), whatever scl_inter says.
  patch<float>(bytes, kSlope, 0.0f);
  write_bytes(dir / "scl.nii", bytes);
  expect_index_values(read_volume(dir / "scl.nii"));
}

// Reverses the byte order of every multi-byte NIfTI-1 header field and of the voxels.
std::string byte_swapped_nifti1(std::string b, int bytes_per_voxel) {
  auto swap_at = [&](std::size_t offset, int width) {
    for (int i = 0; i < width / 2; ++i) std::swap(b[offset + i], b[offset + width - 1 - i]);
  };
  swap_at(0, 4);                                             // sizeof_hdr
  swap_at(32, 4);                                            // extents
  swap_at(36, 2);                                            // session_error
  for (int i = 0; i < 8; ++i) swap_at(40 + 2 * i, 2);        // dim
  for (int i = 0; i < 3; ++i) swap_at(56 + 4 * i, 4);        // intent_p1..p3
  for (std::size_t o : {68u, 70u, 72u, 74u}) swap_at(o, 2);  // intent_code .. slice_start
  for (int i = 0; i < 8; ++i) swap_at(kPixdim + 4 * i, 4);   // pixdim
  for (std::size_t o : {108u, 112u, 116u}) swap_at(o, 4);    // vox_offset, scl_slope, scl_inter
  swap_at(120, 2);                                           // slice_end
  for (int i = 0; i < 6; ++i) swap_at(124 + 4 * i, 4);       // cal_max .. glmin
  swap_at(kQformCode, 2);
  swap_at(kSformCode, 2);
  for (int i = 0; i < 18; ++i) swap_at(256 + 4 * i, 4);  // quatern, qoffset, srow
  for (std::size_t o = kData; o + bytes_per_voxel <= b.size(); o += bytes_per_voxel)
    swap_at(o, bytes_per_voxel);
  return b;
}

TEST(NiftiIo, ByteSwappedHeaderReads) {
  ScratchDir dir;
  const Eigen::Matrix4d a = test::oblique_flipped_affine();
  const Volume in =
      make_volume({5, 4, 3}, a, [](int i, int j, int k) { return index_value(i, j, k) * 40.0f - 2000.0f; });
  write_nifti(dir / "le.nii", in, NiftiType::kInt16);
  const std::string le = read_bytes(dir / "le.nii");
  const std::string be = byte_swapped_nifti1(le, 2);
  ASSERT_NE(le, be);
  write_bytes(dir / "be.nii", be);
  VolumeInfo info;
  const Volume out = read_volume(dir / "be.nii", {}, &info);
  EXPECT_EQ(info.world_transform, "sform");
  expect_affine_near(out.geometry.voxel_to_ras, a, 1e-5);
  EXPECT_EQ(out.voxels, in.voxels);

  // And the qform of a big-endian file (quaternion and qfac swapped too).
  std::string be_q = be;
  be_q[kSformCode] = 0;
  be_q[kSformCode + 1] = 0;
  test::write_gzip(dir / "be_q.nii.gz", be_q);
  const Volume out_q = read_volume(dir / "be_q.nii.gz", {}, &info);
  EXPECT_EQ(info.world_transform, "qform");
  expect_affine_near(out_q.geometry.voxel_to_ras, a, 1e-4);
  EXPECT_EQ(out_q.voxels, in.voxels);
}

// A NIfTI-2 file written by hand (540-byte header, 4 bytes of extension flag, float32).
std::string nifti2_file(const std::array<int, 3>& size, const Eigen::Matrix4d& sform,
                        const std::vector<float>& voxels, int qform_code, int sform_code) {
  std::string b(544, '\0');
  patch<int>(b, 0, 540);
  std::memcpy(&b[4], "n+2\0\r\n\032\n", 8);
  patch<std::int16_t>(b, 12, 16);  // float32
  patch<std::int16_t>(b, 14, 32);
  const std::int64_t dim[8] = {3, size[0], size[1], size[2], 1, 1, 1, 1};
  for (int i = 0; i < 8; ++i) patch<std::int64_t>(b, 16 + 8 * static_cast<std::size_t>(i), dim[i]);
  const Eigen::Vector3d sp = sform.topLeftCorner<3, 3>().colwise().norm().transpose();
  const double pixdim[8] = {1, sp[0], sp[1], sp[2], 1, 1, 1, 1};
  for (int i = 0; i < 8; ++i) patch<double>(b, 104 + 8 * static_cast<std::size_t>(i), pixdim[i]);
  patch<std::int64_t>(b, 168, 544);  // vox_offset
  patch<double>(b, 176, 1.0);        // scl_slope
  patch<int>(b, 344, qform_code);
  patch<int>(b, 348, sform_code);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c)
      patch<double>(b, 400 + 32 * static_cast<std::size_t>(r) + 8 * static_cast<std::size_t>(c), sform(r, c));
  patch<int>(b, 500, 10);  // xyzt_units: mm, s
  b.append(reinterpret_cast<const char*>(voxels.data()), voxels.size() * sizeof(float));
  return b;
}

TEST(NiftiIo, ReadsNifti2) {
  ScratchDir dir;
  const Eigen::Matrix4d a = test::oblique_flipped_affine();
  const Volume in = make_volume({5, 4, 3}, a, index_value);
  const std::string bytes = nifti2_file(in.geometry.size, a, in.voxels, 0, 1);
  write_bytes(dir / "n2.nii", bytes);
  test::write_gzip(dir / "n2.nii.gz", bytes);
  for (const char* name : {"n2.nii", "n2.nii.gz"}) {
    VolumeInfo info;
    const Volume out = read_volume(dir / name, {}, &info);
    EXPECT_EQ(info.format, "nifti2") << name;
    EXPECT_EQ(info.world_transform, "sform") << name;
    EXPECT_EQ(out.geometry.size, in.geometry.size) << name;
    expect_affine_near(out.geometry.voxel_to_ras, a, 1e-12);  // doubles: exact
    EXPECT_EQ(out.voxels, in.voxels) << name;
  }
}

TEST(NiftiIo, AGzipStreamOfOneMemberOrSeveralReadsAsThePlainFile) {
  // One member, and two members (the file cut in two and each half gzipped, as `cat a.gz b.gz`
  // makes), are inflated whole by libdeflate: the same voxels as the plain file.
  ScratchDir dir;
  const Eigen::Matrix4d a = test::oblique_flipped_affine();
  const Volume in = make_volume({9, 7, 6}, a, index_value);
  const std::string bytes = nifti2_file(in.geometry.size, a, in.voxels, 0, 1);
  write_bytes(dir / "plain.nii", bytes);
  test::write_gzip(dir / "one.nii.gz", bytes);
  test::write_gzip(dir / "first.gz", bytes.substr(0, 700));
  test::write_gzip(dir / "second.gz", bytes.substr(700));
  write_bytes(dir / "two.nii.gz", read_bytes(dir / "first.gz") + read_bytes(dir / "second.gz"));
  const Volume plain = read_volume(dir / "plain.nii");
  EXPECT_EQ(plain.voxels, in.voxels);
  for (const char* name : {"one.nii.gz", "two.nii.gz"}) {
    const Volume out = read_volume(dir / name);
    EXPECT_EQ(out.geometry.size, in.geometry.size) << name;
    EXPECT_EQ(out.voxels, plain.voxels) << name;
  }
  // More bytes after the voxels than the header describes: refused as before, on either path.
  test::write_gzip(dir / "more.nii.gz", bytes + std::string(16, '\0'));
  EXPECT_THROW(read_volume(dir / "more.nii.gz"), InvalidInputError);
}

TEST(NiftiIo, WriterOutputIsLittleEndianNifti1WithBothTransforms) {
  ScratchDir dir;
  const Volume in = make_volume({4, 3, 2}, test::oblique_flipped_affine(), index_value);
  write_nifti(dir / "w.nii", in);
  const std::string b = read_bytes(dir / "w.nii");
  ASSERT_EQ(b.size(), kData + 4 * 24u);
  int sizeof_hdr = 0;
  std::memcpy(&sizeof_hdr, b.data(), 4);
  EXPECT_EQ(sizeof_hdr, 348);
  EXPECT_EQ(std::memcmp(b.data() + 344, "n+1\0", 4), 0);
  short q = 0, s = 0;
  std::memcpy(&q, b.data() + kQformCode, 2);
  std::memcpy(&s, b.data() + kSformCode, 2);
  EXPECT_EQ(q, 1);
  EXPECT_EQ(s, 1);
  float qfac = 0;
  std::memcpy(&qfac, b.data() + kPixdim, 4);
  EXPECT_EQ(qfac, -1.0f) << "negative determinant";
}

}  // namespace
}  // namespace brainmatch::volume
