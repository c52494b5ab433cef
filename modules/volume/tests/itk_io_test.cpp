// Formats read through ITK (NRRD, MetaImage, MINC, DICOM series): ITK's LPS geometry
// must come out as voxel-to-RAS. The files are written by itk_writers.cpp (ITK-only).
#include <gtest/gtest.h>

#include <cmath>

#include "brainmatch/volume/io.h"
#include "itk_writers.h"
#include "volume_test_util.h"

namespace brainmatch::volume {
namespace {

namespace fs = std::filesystem;

using test::expect_invalid_input;
using test::ItkImage;
using test::ScratchDir;

// An orthonormal direction (row-major): rotation of 25 degrees about z, then -15 about y.
std::array<double, 9> oblique_direction() {
  const double pi = 3.14159265358979323846;
  const double a = 25.0 * pi / 180.0, b = -15.0 * pi / 180.0;
  Eigen::Matrix3d rz, ry;
  rz << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  ry << std::cos(b), 0, std::sin(b), 0, 1, 0, -std::sin(b), 0, std::cos(b);
  const Eigen::Matrix3d d = ry * rz;
  std::array<double, 9> out{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[3 * r + c] = d(r, c);
  return out;
}

ItkImage oblique_image(const std::array<int, 3>& size, int volumes = 1) {
  ItkImage im;
  im.size = size;
  im.volumes = volumes;
  im.spacing = {0.7, 1.1, 2.3};
  im.origin = {10.5, -20.25, 30.0};
  im.direction = oblique_direction();
  for (int t = 0; t < volumes; ++t)
    for (int k = 0; k < size[2]; ++k)
      for (int j = 0; j < size[1]; ++j)
        for (int i = 0; i < size[0]; ++i)
          im.voxels.push_back(test::index_value(i, j, k) + 1000.0f * static_cast<float>(t));
  return im;
}

// What brainmatch must report: RAS = diag(-1, -1, 1) * LPS affine.
Eigen::Matrix4d expected_ras(const ItkImage& im) {
  Eigen::Matrix4d lps = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) lps(r, c) = im.direction[3 * r + c] * im.spacing[c];
    lps(r, 3) = im.origin[r];
  }
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip(0, 0) = -1;
  flip(1, 1) = -1;
  return flip * lps;
}

void expect_geometry(const Volume& v, const ItkImage& im, double tol) {
  ASSERT_EQ(v.geometry.size, im.size);
  const Eigen::Matrix4d expected = expected_ras(im);
  EXPECT_LT((v.geometry.voxel_to_ras - expected).cwiseAbs().maxCoeff(), tol)
      << "actual\n"
      << v.geometry.voxel_to_ras << "\nexpected\n"
      << expected;
}

void expect_values(const Volume& v, float offset = 0.0f) {
  for (int k = 0; k < v.geometry.size[2]; ++k)
    for (int j = 0; j < v.geometry.size[1]; ++j)
      for (int i = 0; i < v.geometry.size[0]; ++i)
        ASSERT_EQ(v.at(i, j, k), test::index_value(i, j, k) + offset) << i << "," << j << "," << k;
}

TEST(ItkIo, ReadsNrrdAndMhaInRas) {
  ScratchDir dir;
  const ItkImage im = oblique_image({6, 5, 4});
  for (const char* name : {"oblique.nrrd", "oblique.mha"}) {
    test::write_itk_image(dir / name, im);
    VolumeInfo info;
    const Volume v = read_volume(dir / name, {}, &info);
    EXPECT_EQ(info.world_transform, "itk");
    EXPECT_EQ(info.format,
              std::string(name).find("nrrd") != std::string::npos ? "NrrdImageIO" : "MetaImageIO");
    expect_geometry(v, im, 1e-5);
    expect_values(v);
  }
}

TEST(ItkIo, ReadsMinc) {
  ScratchDir dir;
  const ItkImage im = oblique_image({6, 5, 4});
  test::write_itk_image(dir / "oblique.mnc", im);
  VolumeInfo info;
  const Volume v = read_volume(dir / "oblique.mnc", {}, &info);
  EXPECT_EQ(info.format, "MINCImageIO");
  expect_geometry(v, im, 1e-5);
  expect_values(v);
}

TEST(ItkIo, FourDNrrdNeedsVolumeIndex) {
  ScratchDir dir;
  const ItkImage im = oblique_image({5, 4, 3}, 3);
  test::write_itk_image(dir / "4d.nrrd", im);
  expect_invalid_input([&] { read_volume(dir / "4d.nrrd"); }, dir / "4d.nrrd", {"3 volumes", "--volume"});
  ReadOptions o;
  o.volume_index = 5;
  expect_invalid_input([&] { read_volume(dir / "4d.nrrd", o); }, dir / "4d.nrrd", {"out of range"});
  o.volume_index = 1;
  VolumeInfo info;
  const Volume v = read_volume(dir / "4d.nrrd", o, &info);
  EXPECT_EQ(info.volumes_in_file, 3);
  expect_geometry(v, im, 1e-5);
  expect_values(v, 1000.0f);
}

TEST(ItkIo, TwoDNrrdIsRefused) {
  ScratchDir dir;
  ItkImage im = oblique_image({6, 5, 1});
  test::write_itk_image(dir / "slice.nrrd", im);
  expect_invalid_input([&] { read_volume(dir / "slice.nrrd"); }, dir / "slice.nrrd", {"2-D"});
}

TEST(ItkIo, MemoryBudgetAppliesToItkFormats) {
  ScratchDir dir;
  test::write_itk_image(dir / "m.mha", oblique_image({6, 5, 4}));
  ReadOptions o;
  o.max_memory_gb = 1e-7;  // 107 bytes < 6 * 5 * 4 * 4
  expect_invalid_input([&] { read_volume(dir / "m.mha", o); }, dir / "m.mha", {"memory budget"});
}

TEST(ItkIo, TruncatedNrrdIsRefused) {
  ScratchDir dir;
  test::write_itk_image(dir / "t.nrrd", oblique_image({16, 16, 16}));
  std::string bytes = test::read_bytes(dir / "t.nrrd");
  bytes.resize(bytes.size() - 4000);
  test::write_bytes(dir / "t.nrrd", bytes);
  expect_invalid_input([&] { read_volume(dir / "t.nrrd"); }, dir / "t.nrrd", {"truncated or corrupt"});
}

TEST(ItkIo, ReadsHdrImgPair) {
  ScratchDir dir;
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity();
  a.diagonal() << 1.5, 2.0, 2.5, 1.0;
  a.topRightCorner<3, 1>() << -30, 40, -50;
  const Volume in = test::make_volume({5, 4, 3}, a, test::index_value);
  write_nifti(dir / "pair.nii", in);
  std::string bytes = test::read_bytes(dir / "pair.nii");
  std::string header = bytes.substr(0, 348);
  header[345] = 'i';                      // magic "ni1": header and data in two files
  test::patch<float>(header, 108, 0.0f);  // vox_offset
  test::write_bytes(dir / "pair.hdr", header);
  test::write_bytes(dir / "pair.img", bytes.substr(352));
  VolumeInfo info;
  const Volume v = read_volume(dir / "pair.hdr", {}, &info);
  EXPECT_EQ(info.format, "NiftiImageIO");
  EXPECT_LT((v.geometry.voxel_to_ras - a).cwiseAbs().maxCoeff(), 1e-5) << v.geometry.voxel_to_ras;
  EXPECT_EQ(v.voxels, in.voxels);
}

// Two series of one study in one folder: A oblique, B axis-aligned with other values.
struct TwoSeries {
  std::string study = "1.2.826.0.1.3680043.2.1125.1.777";
  std::string uid_a = "1.2.826.0.1.3680043.2.1125.1.777.1";
  std::string uid_b = "1.2.826.0.1.3680043.2.1125.1.777.2";
  ItkImage a, b;

  explicit TwoSeries(const fs::path& folder) {
    a = oblique_image({8, 7, 5});
    a.spacing = {0.9, 0.8, 1.5};
    b.size = {6, 6, 4};
    b.spacing = {1.0, 1.0, 2.0};
    b.origin = {-50, -60, -70};
    for (int k = 0; k < 4; ++k)
      for (int j = 0; j < 6; ++j)
        for (int i = 0; i < 6; ++i) b.voxels.push_back(test::index_value(i, j, k) + 2000.0f);
    test::write_dicom_series(folder, "a", a, study, uid_a);
    test::write_dicom_series(folder, "b", b, study, uid_b);
  }
};

TEST(Dicom, TwoSeriesInOneFolderNeedSeriesUid) {
  ScratchDir dir;
  const TwoSeries s(dir.path());
  expect_invalid_input([&] { read_volume(dir.path()); }, dir.path(),
                       {"2 DICOM series", s.uid_a, s.uid_b, "--series"});
  ReadOptions o;
  o.series_uid = "1.2.3.999";
  expect_invalid_input([&] { read_volume(dir.path(), o); }, dir.path(),
                       {"no series 1.2.3.999", s.uid_a, s.uid_b});
}

TEST(Dicom, ListsBothSeriesWithTheirFiles) {
  ScratchDir dir;
  const TwoSeries s(dir.path());
  const auto series = list_dicom_series(dir.path());
  ASSERT_EQ(series.size(), 2u);
  int files_a = 0, files_b = 0;
  for (const auto& x : series) {
    if (x.uid == s.uid_a) files_a = x.files;
    if (x.uid == s.uid_b) files_b = x.files;
  }
  EXPECT_EQ(files_a, 5);
  EXPECT_EQ(files_b, 4);
}

TEST(Dicom, SeriesUidSelectsThatSeriesWithItsGeometry) {
  ScratchDir dir;
  const TwoSeries s(dir.path());
  ReadOptions o;
  o.series_uid = s.uid_a;
  VolumeInfo info;
  const Volume a = read_volume(dir.path(), o, &info);
  EXPECT_EQ(info.format, "dicom");
  EXPECT_EQ(info.series_uid, s.uid_a);
  expect_geometry(a, s.a, 1e-4);
  expect_values(a);

  o.series_uid = s.uid_b;
  const Volume b = read_volume(dir.path(), o, &info);
  EXPECT_EQ(info.series_uid, s.uid_b);
  expect_geometry(b, s.b, 1e-4);
  expect_values(b, 2000.0f);
}

TEST(Dicom, SingleSeriesFolderReadsWithoutUid) {
  ScratchDir dir;
  const ItkImage a = oblique_image({8, 7, 5});
  test::write_dicom_series(dir.path(), "only", a, "1.2.3.4", "1.2.3.4.5");
  VolumeInfo info;
  const Volume v = read_volume(dir.path(), {}, &info);
  EXPECT_EQ(info.series_uid, "1.2.3.4.5");
  expect_geometry(v, a, 1e-4);
  expect_values(v);
}

}  // namespace
}  // namespace brainmatch::volume
