#pragma once
// Test-only writers of ITK formats (NRRD, MetaImage, MINC, DICOM series). They live in
// itk_writers.cpp, which includes ITK and no brainmatch header: ITK 5.2 bundles its own
// Eigen, which clashes with Debian's Eigen used by brainmatch. Plain types only here.
#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace brainmatch::volume::test {

//! An image in ITK's convention: LPS world, direction row-major (columns are the unit
//! world directions of the i, j, k axes), voxels i fastest, then j, k, then the volume.
struct ItkImage {
  std::array<int, 3> size{0, 0, 0};
  int volumes = 1;  //!< > 1 writes a 4-D image
  std::array<double, 3> spacing{1, 1, 1};
  std::array<double, 3> origin{0, 0, 0};
  std::array<double, 9> direction{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::vector<float> voxels;
};

//! Writes `image` with the ImageIO of the extension: .nrrd, .mha or .mnc.
void write_itk_image(const std::filesystem::path& path, const ItkImage& image);

//! Writes `in` (rounded to int16) as one DICOM MR file per slice into `folder`, named
//! `prefix`NNN.dcm, with the given Study and Series Instance UIDs.
void write_dicom_series(const std::filesystem::path& folder, const std::string& prefix, const ItkImage& in,
                        const std::string& study_uid, const std::string& series_uid);

}  // namespace brainmatch::volume::test
