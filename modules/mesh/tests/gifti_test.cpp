#include "brainmatch/mesh/gifti.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "brainmatch/core/error.h"
#include "brainmatch/testing/scratch.h"

using namespace brainmatch;
using namespace brainmatch::mesh;
namespace fs = std::filesystem;

TEST(Gifti, SurfaceRoundTripKeepsCoordinatesAndTriangles) {
  TriangleMesh m;
  m.vertices = {{-71.25, 12.5, 3.0}, {1e-3, -2.0, 88.125}, {0, 0, 0}, {5, 6, 7}};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  const fs::path p = brainmatch::testing::scratch_path("gifti_test.surf.gii");
  write_gifti(p, surface_to_gifti(m));
  const TriangleMesh back = gifti_to_surface(read_gifti(p), p);
  ASSERT_EQ(back.vertex_count(), 4);
  EXPECT_EQ(back.faces, m.faces);
  for (int i = 0; i < 4; ++i) EXPECT_LT((back.vertices[i] - m.vertices[i]).norm(), 1e-5);
  fs::remove(p);
}

namespace {

// A label file: two labels (0 and 7, the second named `name`) and five vertex labels.
GiftiFile label_file(const std::string& name) {
  GiftiFile f;
  f.labels = {{0, "unknown", {0, 0, 0, 0}}, {7, name, {1, 0.5f, 0.25f, 1}}};
  GiftiArray a;
  a.intent = "NIFTI_INTENT_LABEL";
  a.is_float = false;
  a.rows = 5;
  a.ints = {0, 7, 7, 0, 7};
  f.arrays.push_back(a);
  return f;
}

}  // namespace

// Workbench reads a surface's structure from its POINTSET array and a label or metric file's
// from the file: set_structure writes both, and a later call replaces the earlier one.
TEST(Gifti, StructureIsRecordedOnTheFileAndThePointSet) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  const fs::path p = brainmatch::testing::scratch_path("gifti_structure.surf.gii");
  write_gifti(p, surface_to_gifti(m, {"CortexLeft", "GrayWhite"}));
  const GiftiFile back = read_gifti(p);
  EXPECT_EQ(back.metadata.at("AnatomicalStructurePrimary"), "CortexLeft");
  EXPECT_EQ(back.metadata.at("AnatomicalStructureSecondary"), "GrayWhite");
  ASSERT_EQ(back.arrays.size(), 2u);
  EXPECT_EQ(back.arrays[0].metadata.at("AnatomicalStructurePrimary"), "CortexLeft");
  EXPECT_EQ(back.arrays[0].metadata.at("AnatomicalStructureSecondary"), "GrayWhite");
  EXPECT_EQ(back.arrays[0].metadata.at("GeometricType"), "Anatomical");
  EXPECT_EQ(back.arrays[1].metadata.count("AnatomicalStructurePrimary"), 0u);  // the triangles
  fs::remove(p);

  GiftiFile labels = label_file("x");
  set_structure(labels, {"CortexRight", "Pial"});
  set_structure(labels, {"Cortex", ""});
  EXPECT_EQ(labels.metadata.at("AnatomicalStructurePrimary"), "Cortex");
  EXPECT_EQ(labels.metadata.count("AnatomicalStructureSecondary"), 0u);
  EXPECT_EQ(labels.arrays[0].metadata.count("AnatomicalStructurePrimary"), 0u);  // not a point set
  EXPECT_THROW(set_structure(labels, {"", ""}), std::invalid_argument);
}

TEST(Gifti, LabelTableAndIntArrayRoundTrip) {
  const GiftiFile f = label_file("sulcus <7> & co");
  const GiftiArray& a = f.arrays[0];
  const fs::path p = brainmatch::testing::scratch_path("gifti_label.label.gii");
  write_gifti(p, f);
  const GiftiFile back = read_gifti(p);
  ASSERT_EQ(back.labels.size(), 2u);
  EXPECT_EQ(back.labels[1].key, 7);
  EXPECT_EQ(back.labels[1].name, "sulcus <7> & co");
  EXPECT_FLOAT_EQ(back.labels[1].rgba[1], 0.5f);
  ASSERT_EQ(back.arrays.size(), 1u);
  EXPECT_EQ(back.arrays[0].ints, a.ints);
  fs::remove(p);
}

TEST(Gifti, RejectsFileThatIsNotGifti) {
  const fs::path p = brainmatch::testing::scratch_path("not_gifti.gii");
  std::ofstream(p) << "hello";
  EXPECT_THROW(read_gifti(p), InvalidInputError);
  fs::remove(p);
}

TEST(Gifti, UncompressedFloatArrayRoundTripsAsBase64Binary) {
  GiftiFile f;
  GiftiArray a;
  a.intent = "NIFTI_INTENT_SHAPE";
  a.rows = 4;
  a.floats = {-0.125f, 3.5e-7f, 42.0f, -1e6f};
  a.compress = false;
  f.arrays.push_back(a);
  const std::string xml = encode_gifti(f);
  EXPECT_NE(xml.find("Encoding=\"Base64Binary\""), std::string::npos);
  EXPECT_EQ(xml.find("GZipBase64Binary"), std::string::npos);
  const fs::path p = brainmatch::testing::scratch_path("gifti_raw.shape.gii");
  write_gifti(p, f);
  const GiftiFile back = read_gifti(p);
  ASSERT_EQ(back.arrays.size(), 1u);
  EXPECT_EQ(back.arrays[0].floats, a.floats);
  fs::remove(p);
}

// Damaged attributes: one InvalidInputError naming the file and the attribute, never a raw
// library message (std::stoi's "stoi"), and no allocation for sizes the data cannot hold.
TEST(Gifti, DamagedAttributesNameTheFileAndTheAttribute) {
  const std::string good = encode_gifti(label_file("seven"));
  struct Case {
    std::string from, to, says;
  };
  const std::vector<Case> cases = {
      {"Dim0=\"5\"", "Dim0=\"abc\"", "Dim0=\"abc\" is not an integer"},
      {"Dim0=\"5\"", "Dim0=\"\"", "Dim0=\"\" is not an integer"},
      {"Dim0=\"5\"", "Dim0=\"-3\"", "Dim0=\"-3\" is not an integer"},
      {"Dim0=\"5\"", "Dim0=\"99999999999999999999\"", "is not an integer"},
      {"Dim0=\"5\"", "Dim0=\"2000000000\"", "claims 2000000000 x 1 values"},
      {"Dimensionality=\"1\"", "Dimensionality=\"x\"", "Dimensionality=\"x\" is not an integer"},
      {"Key=\"7\"", "Key=\"abc\"", "Key=\"abc\" is not an integer"},
      {"Red=\"1\"", "Red=\"red\"", "Red=\"red\" is not a number"},
  };
  for (const auto& c : cases) {
    std::string xml = good;
    const auto at = xml.find(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    xml.replace(at, c.from.size(), c.to);
    const fs::path p = brainmatch::testing::scratch_path("damaged.label.gii");
    std::ofstream(p, std::ios::binary) << xml;
    try {
      read_gifti(p);
      ADD_FAILURE() << c.to << " was read";
    } catch (const InvalidInputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind(p.string() + ": ", 0), 0u) << what;
      EXPECT_NE(what.find(c.says), std::string::npos) << what;
    }
    fs::remove(p);
  }
}

namespace {

// A two-vertex, one-column-or-three-column GIFTI with one ASCII DataArray.
std::string ascii_gifti(const std::string& type, const std::string& dims, const std::string& data,
                        const std::string& extra = "") {
  return "<?xml version=\"1.0\"?>\n<GIFTI Version=\"1.0\" NumberOfDataArrays=\"1\">\n"
         "<DataArray Intent=\"NIFTI_INTENT_SHAPE\" DataType=\"" + type + "\" " + dims + " " + extra +
         " Encoding=\"ASCII\" Endian=\"LittleEndian\"><Data>" + data + "</Data></DataArray></GIFTI>\n";
}

GiftiFile read_text(const std::string& xml) {
  const fs::path p = brainmatch::testing::scratch_path("ascii.shape.gii");
  std::ofstream(p, std::ios::binary) << xml;
  GiftiFile f = read_gifti(p);
  fs::remove(p);
  return f;
}

}  // namespace

// Found by the GIFTI fuzzer (fuzz/gifti_fuzz.cpp): an ASCII value out of the int range was
// converted with undefined behaviour, and a word that is not a number was read as 0.
TEST(Gifti, AsciiValuesOutOfRangeOrNotNumbersAreRefused) {
  const std::string one = "Dimensionality=\"1\" Dim0=\"2\"";
  EXPECT_EQ(read_text(ascii_gifti("NIFTI_TYPE_INT32", one, "7 -3")).arrays[0].ints, (std::vector<std::int32_t>{7, -3}));
  for (const char* bad : {"7 21474836470", "7 x", "7", "7 1.5", "7 nan"}) {
    EXPECT_THROW(read_text(ascii_gifti("NIFTI_TYPE_INT32", one, bad)), InvalidInputError) << bad;
  }
  EXPECT_THROW(read_text(ascii_gifti("NIFTI_TYPE_FLOAT32", one, "1 1e39")), InvalidInputError);
  EXPECT_THROW(read_text(ascii_gifti("NIFTI_TYPE_UINT8", one, "1 256")), InvalidInputError);
  EXPECT_THROW(read_text(ascii_gifti("NIFTI_TYPE_FLOAT64", one, "1 2")), InvalidInputError);
}

TEST(Gifti, ColumnMajorArraysAreReadInRowMajorOrder) {
  const std::string dims = "Dimensionality=\"2\" Dim0=\"2\" Dim1=\"3\"";
  const auto row = read_text(ascii_gifti("NIFTI_TYPE_INT32", dims, "1 2 3 4 5 6", "ArrayIndexingOrder=\"RowMajorOrder\""));
  const auto col = read_text(ascii_gifti("NIFTI_TYPE_INT32", dims, "1 4 2 5 3 6", "ArrayIndexingOrder=\"ColumnMajorOrder\""));
  EXPECT_EQ(row.arrays[0].ints, (std::vector<std::int32_t>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(col.arrays[0].ints, row.arrays[0].ints);
}

// Found by the GIFTI fuzzer: an array of no values copied from a null pointer (undefined).
TEST(Gifti, AnArrayOfNoValuesReadsAsEmpty) {
  for (const char* type : {"NIFTI_TYPE_FLOAT32", "NIFTI_TYPE_INT32"}) {
    const auto f = read_text(ascii_gifti(type, "Dimensionality=\"1\" Dim0=\"0\"", ""));
    ASSERT_EQ(f.arrays.size(), 1u);
    EXPECT_EQ(f.arrays[0].rows, 0);
    EXPECT_TRUE(f.arrays[0].floats.empty() && f.arrays[0].ints.empty());
  }
}

// UINT8 values above 127 were read through a signed char as negative numbers.
TEST(Gifti, Uint8ValuesAbove127StayPositive) {
  const std::string xml =
      "<?xml version=\"1.0\"?>\n<GIFTI Version=\"1.0\" NumberOfDataArrays=\"1\">\n"
      "<DataArray Intent=\"NIFTI_INTENT_SHAPE\" DataType=\"NIFTI_TYPE_UINT8\" Dimensionality=\"1\" Dim0=\"3\""
      " Encoding=\"Base64Binary\" Endian=\"LittleEndian\"><Data>AYD/</Data></DataArray></GIFTI>\n";  // 1 128 255
  EXPECT_EQ(read_text(xml).arrays[0].ints, (std::vector<std::int32_t>{1, 128, 255}));
}

TEST(Gifti, SurfaceWithANanVertexIsRefused) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, std::nan(""), 0}};
  m.faces = {{0, 1, 2}};
  const fs::path p = brainmatch::testing::scratch_path("nan.surf.gii");
  write_gifti(p, surface_to_gifti(m));
  try {
    gifti_to_surface(read_gifti(p), p);
    ADD_FAILURE() << "a NaN vertex was accepted";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("vertex 2 has a NaN"), std::string::npos) << e.what();
  }
  fs::remove(p);
}
