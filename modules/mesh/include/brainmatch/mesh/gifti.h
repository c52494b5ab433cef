#pragma once
//! \file GIFTI surfaces and per-vertex data (https://www.nitrc.org/projects/gifti/).
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "brainmatch/mesh/triangle_mesh.h"

namespace brainmatch::mesh {

//! One label of a GIFTI label table.
struct GiftiLabel {
  int key = 0;
  std::string name;
  std::array<float, 4> rgba{0, 0, 0, 1};
};

//! One DataArray: either float32 or int32 values, `rows` x `columns`, row-major.
struct GiftiArray {
  std::string intent;  //!< e.g. NIFTI_INTENT_POINTSET, NIFTI_INTENT_TRIANGLE, NIFTI_INTENT_SHAPE
  bool is_float = true;
  int rows = 0;
  int columns = 1;
  std::vector<float> floats;
  std::vector<std::int32_t> ints;
  std::map<std::string, std::string> metadata;
  //! GZipBase64Binary when true, else Base64Binary (for noise-like floats, such as curvature
  //! values, that deflate shrinks by only 5-7 % at a cost of ~30 ms per MB).
  bool compress = true;
};

//! A GIFTI file: file metadata, an optional label table and data arrays.
struct GiftiFile {
  std::map<std::string, std::string> metadata;
  std::vector<GiftiLabel> labels;
  std::vector<GiftiArray> arrays;
};

//! Serialises to GIFTI XML with GZipBase64Binary (or, see GiftiArray::compress, Base64Binary)
//! little-endian arrays. Point sets carry an
//! identity CoordinateSystemTransformMatrix in NIFTI_XFORM_SCANNER_ANAT (world RAS mm).
std::string encode_gifti(const GiftiFile& file);

//! Writes atomically (temporary file, then rename).
void write_gifti(const std::filesystem::path& path, const GiftiFile& file);

//! Reads a GIFTI file (ASCII, Base64Binary or GZipBase64Binary arrays of float32/int32/uint8).
//! Throws IoError or InvalidInputError naming the file.
GiftiFile read_gifti(const std::filesystem::path& path);

//! The anatomy a GIFTI file describes, in the names Connectome Workbench and the GIFTI
//! standard's metadata use (AnatomicalStructurePrimary / AnatomicalStructureSecondary).
struct GiftiStructure {
  std::string primary = "Cortex";  //!< Cortex, CortexLeft or CortexRight
  std::string secondary;           //!< GrayWhite, Pial or MidThickness; empty: not stated
};

//! Records `structure` in the file's metadata (where Workbench reads it for label and metric
//! files) and in the metadata of each POINTSET array (where it reads it for surfaces), with
//! GeometricType Anatomical on the POINTSET.
void set_structure(GiftiFile& file, const GiftiStructure& structure);

//! A surface file: POINTSET (float32 RAS mm) plus TRIANGLE (int32) arrays, with `structure`
//! recorded (see set_structure).
GiftiFile surface_to_gifti(const TriangleMesh& mesh, const GiftiStructure& structure = {});

//! The first POINTSET and TRIANGLE arrays of a GIFTI file as a mesh.
TriangleMesh gifti_to_surface(const GiftiFile& file, const std::filesystem::path& source = {});

}  // namespace brainmatch::mesh
