// The cohort plan (make_plan, write_plan, read_plan: what enters the options hash) and the
// per-subject status logic (missing, interrupted, failed, stale for each reason, complete).
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "brainmatch/cohort/cohort.h"
#include "brainmatch/core/checksum.h"
#include "brainmatch/core/error.h"
#include "brainmatch/core/version.h"
#include "brainmatch/testing/scratch.h"

namespace brainmatch::cohort {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class CohortPlan : public ::testing::Test {
 protected:
  CohortPlan() {
    touch("bids/sub-01/anat/sub-01_T1w.nii.gz", "first");
    touch("bids/sub-02/anat/sub-02_T1w.nii.gz", "second");
    touch("atlas/manifest.json", "{\"format_version\": 1}");
    options_.atlases = {dir_ / "atlas"};
    options_.surface = volume::SurfaceKind::kPial;
    options_.levels = {100, 40, 10};
  }
  void touch(const fs::path& rel, const std::string& text) const {
    fs::create_directories((dir_ / rel.string()).parent_path());
    std::ofstream(dir_ / rel.string(), std::ios::binary | std::ios::trunc) << text;
  }
  Plan plan(const CohortOptions& o) const {
    return make_plan(dir_ / "bids", dir_ / "out", {}, o, "cohort test");
  }
  // A status file for subject `i` as its task writes it when it is complete, one output file.
  json complete_status(const Plan& p, std::size_t i) const {
    const fs::path folder = p.out / p.subjects[i].folder;
    fs::create_directories(folder / "labels");
    std::ofstream(folder / "labels" / "dseg.nii.gz", std::ios::binary) << "labels";
    const FileDigest d = digest_path(p.subjects[i].input);
    return {{"status", "complete"},
            {"options_hash", p.options_hash},
            {"brainmatch_version", version()},
            {"input_crc32", d.hex()},
            {"input_bytes", d.bytes},
            {"seconds", 12.5},
            {"files", json::array({{{"path", "labels/dseg.nii.gz"}, {"bytes", 6}}})}};
  }
  void write_status(const Plan& p, std::size_t i, const json& j) const {
    const fs::path folder = p.out / p.subjects[i].folder;
    fs::create_directories(folder);
    std::ofstream(folder / "brainmatch-status.json", std::ios::trunc) << j.dump();
  }
  brainmatch::testing::ScratchDir dir_;
  CohortOptions options_;
};

TEST_F(CohortPlan, WrittenPlanReadsBackWithTheSameSubjectsOptionsAndHash) {
  const Plan p = plan(options_);
  ASSERT_EQ(p.subjects.size(), 2u);
  write_plan(p);
  const Plan back = read_plan(dir_ / "out");
  ASSERT_EQ(back.subjects.size(), 2u);
  EXPECT_EQ(back.subjects[1].id, "sub-02");
  EXPECT_EQ(back.subjects[1].input, p.subjects[1].input);
  EXPECT_EQ(back.options.surface, volume::SurfaceKind::kPial);
  EXPECT_EQ(back.options.levels, options_.levels);
  EXPECT_EQ(back.options_hash, p.options_hash);
  EXPECT_EQ(back.atlas_crc32, p.atlas_crc32);
  EXPECT_EQ(back.options.atlases, p.options.atlases);
  EXPECT_EQ(back.command_line, "cohort test");
  EXPECT_TRUE(fs::exists(dir_ / "out" / "dataset_description.json"));
}

TEST_F(CohortPlan, HashChangesWithTheOptionsAndTheAtlasButNotWithTheOutputFolder) {
  const std::string hash = plan(options_).options_hash;
  CohortOptions white = options_;
  white.surface = volume::SurfaceKind::kWhite;
  EXPECT_NE(plan(white).options_hash, hash);
  CohortOptions unsmoothed = options_;
  unsmoothed.smooth = false;
  EXPECT_NE(plan(unsmoothed).options_hash, hash);
  EXPECT_EQ(make_plan(dir_ / "bids", dir_ / "elsewhere", {}, options_, "other").options_hash, hash);
  touch("atlas/manifest.json", "{\"format_version\": 1, \"rebuilt\": true}");
  EXPECT_NE(plan(options_).options_hash, hash);
}

TEST_F(CohortPlan, RefusesAnAtlasWithoutManifestAndAPlanWithAnUnknownSurface) {
  fs::remove(dir_ / "atlas" / "manifest.json");
  EXPECT_THROW(plan(options_), InvalidInputError);
  touch("atlas/manifest.json", "{}");
  write_plan(plan(options_));
  const fs::path file = dir_ / "out" / "code" / "cohort.json";
  json j;
  std::ifstream(file) >> j;
  j["options"]["surface"] = "grey";
  std::ofstream(file, std::ios::trunc) << j.dump();
  try {
    read_plan(dir_ / "out");
    ADD_FAILURE() << "accepted surface 'grey'";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("grey"), std::string::npos) << e.what();
  }
}

TEST_F(CohortPlan, StatusIsMissingUntilRunAndNamesTheLastLogLineWhenInterrupted) {
  const Plan p = plan(options_);
  write_plan(p);
  SubjectStatus s = subject_status(p, 0);
  EXPECT_EQ(s.state, State::kMissing);
  EXPECT_EQ(s.error, "not run yet");
  std::ofstream(p.out / "logs" / "sub-01.log") << "[brainmatch] read ...\n[brainmatch] hierarchy ...\n\n";
  s = subject_status(p, 0);
  EXPECT_EQ(s.state, State::kMissing);
  EXPECT_EQ(s.error, "interrupted; last log line: [brainmatch] hierarchy ...");
  EXPECT_EQ(pending_subjects(p, false), (std::vector<std::size_t>{0, 1}));
}

TEST_F(CohortPlan, StatusIsCompleteOnlyWhenHashVersionInputAndFilesAgree) {
  const Plan p = plan(options_);
  write_plan(p);
  write_status(p, 0, complete_status(p, 0));
  SubjectStatus s = subject_status(p, 0);
  EXPECT_EQ(s.state, State::kComplete) << s.error;
  EXPECT_DOUBLE_EQ(s.seconds, 12.5);
  EXPECT_EQ(pending_subjects(p, false), (std::vector<std::size_t>{1}));
  EXPECT_EQ(pending_subjects(p, true), (std::vector<std::size_t>{0, 1}));

  json other = complete_status(p, 0);
  other["options_hash"] = "00000000";
  write_status(p, 0, other);
  EXPECT_EQ(subject_status(p, 0).state, State::kStale);
  EXPECT_EQ(subject_status(p, 0).error, "made with other options, atlas or brainmatch version");

  other = complete_status(p, 0);
  other["brainmatch_version"] = "0.0.0-other";
  write_status(p, 0, other);
  EXPECT_EQ(subject_status(p, 0).state, State::kStale);

  write_status(p, 0, complete_status(p, 0));
  touch("bids/sub-01/anat/sub-01_T1w.nii.gz", "first, edited");
  EXPECT_EQ(subject_status(p, 0).state, State::kStale);
  EXPECT_EQ(subject_status(p, 0).error, "the input image changed since");
  EXPECT_EQ(subject_status(p, 0, /*verify_input=*/false).state, State::kComplete);

  write_status(p, 0, complete_status(p, 0));
  std::ofstream(p.out / "sub-01" / "labels" / "dseg.nii.gz", std::ios::trunc) << "cut";
  s = subject_status(p, 0);
  EXPECT_EQ(s.state, State::kStale);
  EXPECT_NE(s.error.find("dseg.nii.gz is missing or changed"), std::string::npos) << s.error;
}

TEST_F(CohortPlan, StatusIsFailedWithTheTasksError) {
  const Plan p = plan(options_);
  write_plan(p);
  write_status(p, 1, {{"status", "failed"}, {"error", "brainmatch: error: not a brain"}, {"seconds", 3.0}});
  const SubjectStatus s = subject_status(p, 1);
  EXPECT_EQ(s.state, State::kFailed);
  EXPECT_EQ(s.error, "brainmatch: error: not a brain");
  EXPECT_STREQ(state_name(s.state), "failed");
}

}  // namespace
}  // namespace brainmatch::cohort
