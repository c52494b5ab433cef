#pragma once
// Internal: the NIfTI reader and writer (see nifti.cpp for why brainmatch has its own).
#include <array>
#include <filesystem>

#include "brainmatch/volume/io.h"

namespace brainmatch::volume {

//! Header fields of the low-level NIfTI writer: write_nifti() uses the defaults, the volume
//! tests every kind (tests/nifti_header_writer.h).
struct NiftiHeaderOptions {
  int sform_code = 1;
  int qform_code = 1;
  bool fill_sform = true;  //!< write srow_* even when sform_code is 0
  bool fill_qform = true;
  std::array<float, 3> pixdim_override{0, 0, 0};  //!< non-zero entries replace pixdim[1..3]
  int extra_volumes = 1;                          //!< dim[4]; voxels are repeated per volume
};

}  // namespace brainmatch::volume

namespace brainmatch::volume::detail {

bool looks_like_nifti(const std::filesystem::path& path);
Volume read_nifti(const std::filesystem::path& path, const ReadOptions& options, VolumeInfo* info);
// The file's bytes (gzip_level 0: plain .nii, else a gzip stream at that zlib level); `name`
// names the file in errors.
std::string encode_nifti_impl(const Volume& volume, NiftiType type, const NiftiHeaderOptions& opt,
                              int gzip_level, const std::string& name);
void write_nifti_impl(const std::filesystem::path& path, const Volume& volume, NiftiType type,
                      const NiftiHeaderOptions& opt);

}  // namespace brainmatch::volume::detail
