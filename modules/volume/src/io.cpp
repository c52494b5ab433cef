#include "brainmatch/volume/io.h"

#include <cmath>

#include "brainmatch/core/error.h"
#include "brainmatch/core/input_file.h"
#include "itk_io.h"
#include "nifti.h"

namespace brainmatch::volume {

namespace fs = std::filesystem;

Eigen::Vector3d VolumeGeometry::spacing() const {
  return voxel_to_ras.topLeftCorner<3, 3>().colwise().norm().transpose();
}

Eigen::Vector3d VolumeGeometry::to_voxel(const Eigen::Vector3d& ras) const {
  return voxel_to_ras.topLeftCorner<3, 3>().inverse() * (ras - voxel_to_ras.topRightCorner<3, 1>());
}

void ReadOptions::validate() const {
  if (volume_index < -1) throw InvalidInputError("--volume must be 0 or more");
  if (!(max_memory_gb > 0)) throw InvalidInputError("--max-memory-gb must be positive");
}

namespace {

// Checks what every reader must guarantee about the voxels themselves.
void check_voxels(const fs::path& path, const Volume& v) {
  if (v.voxels.empty()) throw InvalidInputError(path.string() + ": the image has no voxels");
  std::size_t bad = 0;
  float lo = std::numeric_limits<float>::infinity();
  float hi = -lo;
  for (float x : v.voxels) {
    if (!std::isfinite(x)) {
      ++bad;
      continue;
    }
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  if (bad > 0) {
    throw InvalidInputError(
        path.string() + ": " + std::to_string(bad) +
        " voxels are NaN or infinite; replace them (e.g. with 0) before running brainmatch");
  }
  if (!(hi > lo)) {
    throw InvalidInputError(path.string() + ": every voxel has the same value (" + std::to_string(lo) +
                            "); the image is empty or constant, there is no surface to extract");
  }
}

}  // namespace

namespace {

Volume from_raw(detail::RawVolume raw, VolumeInfo* info) {
  Volume v;
  v.geometry.size = raw.size;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) v.geometry.voxel_to_ras(r, c) = raw.voxel_to_ras[4 * r + c];
  v.voxels = std::move(raw.voxels);
  info->format = raw.format;
  info->world_transform = "itk";
  info->volumes_in_file = raw.volumes_in_file;
  info->series_uid = raw.series_uid;
  return v;
}

}  // namespace

Volume read_volume(const fs::path& path, const ReadOptions& options, VolumeInfo* info) {
  options.validate();
  std::error_code ec;
  if (!fs::exists(path, ec) && !ec) {
    throw InvalidInputError(path.string() + ": no such file or folder; check the path");
  }
  if (!fs::is_directory(path, ec)) require_regular_file(path, "an image");
  Volume v;
  VolumeInfo local;
  VolumeInfo* out = info != nullptr ? info : &local;
  const detail::RawReadOptions raw{options.volume_index, options.series_uid, options.max_memory_gb};
  if (fs::is_directory(path, ec)) {
    v = from_raw(detail::read_dicom_series(path, raw), out);
  } else if (detail::looks_like_nifti(path)) {
    v = detail::read_nifti(path, options, out);
  } else {
    v = from_raw(detail::read_with_itk(path, raw), out);
  }
  check_voxels(path, v);
  return v;
}

std::vector<DicomSeries> list_dicom_series(const fs::path& folder) {
  std::vector<DicomSeries> out;
  for (const auto& s : detail::dicom_series_in(folder)) out.push_back({s.uid, "", s.files});
  return out;
}

std::string encode_nifti(const Volume& volume, NiftiType type, int gzip_level) {
  if (gzip_level < 0 || gzip_level > 9) throw InvalidInputError("encode_nifti: gzip_level must lie in 0..9");
  return detail::encode_nifti_impl(volume, type, NiftiHeaderOptions{}, gzip_level, "NIfTI in memory");
}

void write_nifti(const fs::path& path, const Volume& volume, NiftiType type) {
  detail::write_nifti_impl(path, volume, type, NiftiHeaderOptions{});
}

}  // namespace brainmatch::volume
