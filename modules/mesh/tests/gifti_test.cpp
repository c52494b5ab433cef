#include "brainmatch/mesh/gifti.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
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
