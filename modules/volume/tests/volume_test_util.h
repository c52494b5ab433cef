#pragma once
// Small helpers shared by the volume tests: raw file bytes, volumes, header writers.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

#include "brainmatch/core/error.h"
#include "brainmatch/testing/scratch.h"
#include "brainmatch/volume/io.h"
#include "brainmatch/volume/volume.h"
#include "nifti_header_writer.h"

namespace brainmatch::volume::test {

namespace fs = std::filesystem;

//! A fresh folder per test, removed at the end of the test (the tests' one helper).
using brainmatch::testing::ScratchDir;

inline std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

inline void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

//! Writes `bytes` gzip-compressed.
inline void write_gzip(const fs::path& path, const std::string& bytes) {
  gzFile f = ::gzopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(::gzwrite(f, bytes.data(), static_cast<unsigned>(bytes.size())), static_cast<int>(bytes.size()));
  ::gzclose(f);
}

//! Overwrites sizeof(T) bytes at `offset` with `value` (native, i.e. little-endian, order).
template <typename T>
void patch(std::string& bytes, std::size_t offset, T value) {
  std::memcpy(&bytes[offset], &value, sizeof(T));
}

//! A volume of the given size and voxel-to-RAS map with voxel (i, j, k) = f(i, j, k).
inline Volume make_volume(const std::array<int, 3>& size, const Eigen::Matrix4d& voxel_to_ras,
                          const std::function<float(int, int, int)>& f) {
  Volume v;
  v.geometry.size = size;
  v.geometry.voxel_to_ras = voxel_to_ras;
  v.voxels.resize(v.geometry.voxel_count());
  for (int k = 0; k < size[2]; ++k)
    for (int j = 0; j < size[1]; ++j)
      for (int i = 0; i < size[0]; ++i) v.at(i, j, k) = f(i, j, k);
  return v;
}

//! Voxel values that identify their index: 1 + i + 10 j + 100 k.
inline float index_value(int i, int j, int k) { return static_cast<float>(1 + i + 10 * j + 100 * k); }

//! An oblique, anisotropic voxel-to-RAS map with negative determinant: a rotation of 30
//! degrees about z then 20 degrees about x, times diag(0.8, 1.2, 2.5), with the i axis
//! reversed, and origin (-90.5, 12.25, 40).
inline Eigen::Matrix4d oblique_flipped_affine() {
  const double pi = 3.14159265358979323846;
  const double a = 30.0 * pi / 180.0, b = 20.0 * pi / 180.0;
  Eigen::Matrix3d rz, rx;
  rz << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  rx << 1, 0, 0, 0, std::cos(b), -std::sin(b), 0, std::sin(b), std::cos(b);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rx * rz * Eigen::Vector3d(-0.8, 1.2, 2.5).asDiagonal();
  m.topRightCorner<3, 1>() = Eigen::Vector3d(-90.5, 12.25, 40.0);
  return m;
}

//! Runs `read`, which must throw InvalidInputError whose message contains the file path and
//! every one of `phrases`.
inline void expect_invalid_input(const std::function<void()>& read, const fs::path& path,
                                 const std::vector<std::string>& phrases) {
  try {
    read();
    ADD_FAILURE() << "no InvalidInputError for " << path;
  } catch (const InvalidInputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path.string()), std::string::npos) << "message does not name the file: " << msg;
    for (const auto& p : phrases) {
      EXPECT_NE(msg.find(p), std::string::npos) << "message lacks '" << p << "': " << msg;
    }
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type for " << path << ": " << e.what();
  }
}

}  // namespace brainmatch::volume::test
