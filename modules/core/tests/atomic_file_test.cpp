#include "brainmatch/core/atomic_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "brainmatch/core/error.h"
#include "brainmatch/testing/scratch.h"

namespace fs = std::filesystem;
using namespace brainmatch;

TEST(AtomicFile, WritesContentAndLeavesNoTemporary) {
  const fs::path dir = brainmatch::testing::scratch_path("atomic_test");
  fs::remove_all(dir);
  write_file_atomically(dir / "sub" / "a.txt", "hello");
  std::ifstream in(dir / "sub" / "a.txt");
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), "hello");
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir / "sub")) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
  fs::remove_all(dir);
}

TEST(AtomicFile, ReplacesExistingFileWhole) {
  const fs::path dir = brainmatch::testing::scratch_path("atomic_test2");
  fs::remove_all(dir);
  write_file_atomically(dir / "a.txt", std::string(1000, 'x'));
  write_file_atomically(dir / "a.txt", "short");
  EXPECT_EQ(fs::file_size(dir / "a.txt"), 5u);
  fs::remove_all(dir);
}

TEST(AtomicFile, UnwritableFolderThrowsIoError) {
  if (::geteuid() == 0) {
    // root ignores permissions: use a path below a regular file instead.
  }
  const fs::path dir = brainmatch::testing::scratch_path("atomic_test3");
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "file") << "x";
  EXPECT_THROW(write_file_atomically(dir / "file" / "a.txt", "x"), IoError);
  fs::remove_all(dir);
}
