#pragma once
//! \file Reading and writing volumes in physical space.
#include <filesystem>
#include <string>
#include <vector>

#include "brainmatch/volume/volume.h"

namespace brainmatch::volume {

//! Options for read_volume().
struct ReadOptions {
  int volume_index = -1;       //!< which volume of a 4-D image; -1: the image must be 3-D
  std::string series_uid;      //!< which DICOM series when a folder holds several
  double max_memory_gb = 8.0;  //!< refuse images whose float copy would exceed this
  void validate() const;
};

//! What was read, for provenance (run.json).
struct VolumeInfo {
  std::string format;           //!< "nifti", "dicom" or the ITK ImageIO name
  std::string world_transform;  //!< "sform", "qform", "pixdim" (no transform set) or "itk"
  int volumes_in_file = 1;
  std::string series_uid;
};

//! Reads a scalar volume: NIfTI-1/2 (.nii, .nii.gz, .hdr/.img), a DICOM series folder, or
//! anything ITK reads (NRRD, MetaImage, MINC, ...). Geometry is returned as voxel-to-RAS.
//!
//! For NIfTI the world transform follows nibabel and most viewers: the sform when
//! sform_code > 0, else the qform when qform_code > 0, else the pixdim scaling.
//! Throws InvalidInputError (one line: file, problem, what to do) for a missing file, a file
//! that is not an image, truncated or corrupt data, a 2-D image, a 4-D image with several
//! volumes and no volume_index, an empty or constant image, NaN/Inf voxels, zero or negative
//! spacing, or an image larger than the memory budget.
Volume read_volume(const std::filesystem::path& path, const ReadOptions& options = {},
                   VolumeInfo* info = nullptr);

//! A DICOM series found in a folder.
struct DicomSeries {
  std::string uid;
  std::string description;
  int files = 0;
};

//! Lists the DICOM series in a folder (empty if none).
std::vector<DicomSeries> list_dicom_series(const std::filesystem::path& folder);

//! NIfTI voxel types write_nifti() can store.
enum class NiftiType { kUint8, kInt16, kInt32, kFloat32 };

//! Writes a NIfTI-1 file (.nii or .nii.gz) atomically, with sform and qform both set
//! (code 1, scanner) from the geometry. A qform cannot hold shear: then only the sform is set.
void write_nifti(const std::filesystem::path& path, const Volume& volume,
                 NiftiType type = NiftiType::kFloat32);

//! The bytes write_nifti() would write: a plain .nii (gzip_level 0) or a .nii.gz stream at
//! zlib level 1..9 (write_nifti uses 6).
std::string encode_nifti(const Volume& volume, NiftiType type, int gzip_level);

}  // namespace brainmatch::volume
