#pragma once
// Internal: reading and filtering through ITK. These translation units must not include
// Eigen: ITK 5.2 bundles its own Eigen, which clashes with Debian's. Plain types only.
#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace brainmatch::volume::detail {

struct RawVolume {
  std::array<int, 3> size{0, 0, 0};
  std::array<double, 16> voxel_to_ras{};  // row-major 4x4
  std::vector<float> voxels;
  std::string format;
  std::string series_uid;
  int volumes_in_file = 1;
};

struct RawSeries {
  std::string uid;
  int files = 0;
};

struct RawReadOptions {
  int volume_index = -1;
  std::string series_uid;
  double max_memory_gb = 8.0;
};

std::vector<RawSeries> dicom_series_in(const std::filesystem::path& folder);
RawVolume read_dicom_series(const std::filesystem::path& folder, const RawReadOptions& options);
RawVolume read_with_itk(const std::filesystem::path& path, const RawReadOptions& options);

// Discrete Gaussian smoothing (ITK). sigma_mm == 0: 3-tap kernel, variance 1 voxel^2.
std::vector<float> itk_discrete_gaussian(const std::vector<float>& voxels, const std::array<int, 3>& size,
                                         const std::array<double, 3>& spacing, double sigma_mm);

}  // namespace brainmatch::volume::detail
