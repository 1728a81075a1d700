// Text files: the atomic write and the trimming of read cells (io/text_file.hpp).
#include "rotorbench/io/text_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "rotorbench/io/input_error.hpp"

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(TextFile, TrimmedRemovesWhiteSpaceAtBothEndsOnly) {
  EXPECT_EQ(rb::trimmed("  kT \t\r\n"), "kT");
  EXPECT_EQ(rb::trimmed("N m"), "N m");
  EXPECT_EQ(rb::trimmed("\v\f"), "");
  EXPECT_EQ(rb::trimmed(""), "");
}

TEST(TextFile, AtomicWriteReplacesTheFileAndLeavesNoTemporary) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "rotorbench_text_file_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::filesystem::path p = dir / "out.txt";
  rb::writeFileAtomically(p.string(), "first\n");
  rb::writeFileAtomically(p.string(), "second\n");
  EXPECT_EQ(slurp(p), "second\n");
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  // A folder that does not exist is one InputError naming the path, and nothing is written.
  EXPECT_THROW(rb::writeFileAtomically((dir / "no_such" / "x.txt").string(), "x"), rb::InputError);
  std::filesystem::remove_all(dir);
}

}  // namespace
