// Look-up tables: the BIDS TSV with and without colours, mricron's whitespace-separated
// `.nii.txt` lists (CRLF, a third code column, no colours), and one clear error per bad row.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "brainmatch/core/error.h"
#include "brainmatch/pipeline/transfer_pipeline.h"
#include "brainmatch/testing/scratch.h"

namespace brainmatch::pipeline {
namespace {

std::filesystem::path write_text(const brainmatch::testing::ScratchDir& dir, const std::string& name,
                                 const std::string& text) {
  const auto p = dir / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

// Runs read_lut on `text`, which must be refused with a message naming the file and `phrase`.
void expect_refused(const std::string& text, const std::string& phrase) {
  brainmatch::testing::ScratchDir dir;
  const auto p = write_text(dir, "bad.tsv", text);
  try {
    read_lut(p);
    ADD_FAILURE() << "accepted: " << text;
  } catch (const InvalidInputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(phrase), std::string::npos) << msg;
  }
}

TEST(ReadLut, ReadsMricronNiiTxtWithCrlfAndACodeColumn) {
  brainmatch::testing::ScratchDir dir;
  const auto p = write_text(dir, "aal.nii.txt",
                            "1 Precentral_L 2001\r\n2 Precentral_R 2002\r\n\r\n45 Cuneus_L 5001\r\n");
  const auto lut = read_lut(p);
  ASSERT_EQ(lut.size(), 3u);
  EXPECT_EQ(lut[0].index, 1);
  EXPECT_EQ(lut[0].name, "Precentral_L");
  EXPECT_EQ(lut[2].index, 45);
  EXPECT_EQ(lut[2].name, "Cuneus_L");  // the code column (5001) is neither index nor name
  for (const auto& e : lut) EXPECT_EQ(e.rgb, label_colour(e.index)) << e.index;  // no colours given
}

TEST(ReadLut, ReadsTheRealAalList) {
  const std::filesystem::path aal = "/usr/share/mricron/templates/aal.nii.txt";
  if (!std::filesystem::exists(aal)) GTEST_SKIP() << "mricron-data not installed";
  const auto lut = read_lut(aal);
  ASSERT_EQ(lut.size(), 116u);
  EXPECT_EQ(lut.front().name, "Precentral_L");
  EXPECT_EQ(lut.back().index, 116);
}

TEST(ReadLut, ReadsTsvColumnsByHeaderNameAndColoursWhenGiven) {
  brainmatch::testing::ScratchDir dir;
  const auto p = write_text(dir, "dseg.tsv",
                            "index\tcolor\tname\n"
                            "3\t#ff8000\tleft thing\n"
                            "# a comment\n"
                            "4\tnot-a-colour\tright thing\n");
  const auto lut = read_lut(p);
  ASSERT_EQ(lut.size(), 2u);
  EXPECT_EQ(lut[0].index, 3);
  EXPECT_EQ(lut[0].name, "left thing");  // names may hold spaces in a TSV
  EXPECT_EQ(lut[0].rgb, (Rgb{255, 128, 0}));
  EXPECT_EQ(lut[1].rgb, label_colour(4));  // an unreadable colour falls back to the palette
}

TEST(ReadLut, WritesBackTheTsvItReads) {
  brainmatch::testing::ScratchDir dir;
  const std::string tsv = "index\tname\tcolor\n1\tone\t#0a0b0c\n7\tseven\t#ffffff\n";
  EXPECT_EQ(lut_to_tsv(read_lut(write_text(dir, "lut.tsv", tsv))), tsv);
}

TEST(ReadLut, RefusesARowWithoutAName) {
  expect_refused("1 Precentral_L\n2\n", "line 2 lacks an index or a name");
}

// Found by the LUT fuzzer (fuzz/lut_fuzz.cpp): a TSV row with an empty name was accepted.
TEST(ReadLut, RefusesAnEmptyName) { expect_refused("index\tname\n1\ta\n2\t \n", "index 2 has an empty name"); }

TEST(ReadLut, RefusesANonIntegerIndex) { expect_refused("1 a\n2x b\n", "index '2x' is not an integer"); }

TEST(ReadLut, RefusesARepeatedIndex) { expect_refused("1 a\n1 b\n", "index 1 appears twice"); }

TEST(ReadLut, RefusesAColourThatIsNotHexadecimal) {
  expect_refused("index\tname\tcolor\n1\ta\t#zzzzzz\n", "'#zzzzzz' of index 1 is not #rrggbb");
}

TEST(ReadLut, RefusesAnEmptyTable) { expect_refused("# nothing\n\n", "no entries"); }

TEST(ReadLut, RefusesAMissingFile) {
  EXPECT_THROW(read_lut(brainmatch::testing::scratch_path("no-such-lut.tsv")), InvalidInputError);
}

}  // namespace
}  // namespace brainmatch::pipeline
