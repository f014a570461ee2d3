// File reads and writes: whole-file reads, atomic writes, and reads of user-named files (only
// regular files within a size limit, checked before reading, so a FIFO cannot block and
// /dev/zero cannot exhaust memory).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <string_view>

#include "core/io.h"

namespace curricullm {
namespace {

namespace fs = std::filesystem;

std::string error_of(const std::string& path, size_t limit) {
  try {
    read_file_limited(path, limit);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ReadFileLimited, RegularFilesWithinTheLimitOnly) {
  const std::string dir = fs::temp_directory_path().string() + "/curricullm_io_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  write_file_atomic(dir + "/ok.cpp", "float reward_curriculum(const State& s) { return 1; }\n");
  EXPECT_EQ(read_file_limited(dir + "/ok.cpp", 1000).size(), 54u);
  EXPECT_EQ(read_file_limited(dir + "/ok.cpp", 54).size(), 54u);  // exactly the limit
  EXPECT_EQ(error_of(dir + "/ok.cpp", 53),
            "cannot read " + dir + "/ok.cpp: 54 bytes, more than the 53 allowed");
  EXPECT_EQ(error_of(dir, 10), "cannot read " + dir + ": is a directory, not a file");
  EXPECT_EQ(error_of("/dev/zero", 10), "cannot read /dev/zero: not a regular file");
  ASSERT_EQ(::mkfifo((dir + "/fifo").c_str(), 0600), 0);
  EXPECT_EQ(error_of(dir + "/fifo", 10), "cannot read " + dir + "/fifo: not a regular file");
  EXPECT_EQ(error_of(dir + "/missing", 10),
            "cannot read " + dir + "/missing: No such file or directory");
}

// read_file reads what fstat sizes in place and then to the end: a file whose size fstat
// reports as 0 (/proc) still reads whole; pieces written atomically are their concatenation.
TEST(ReadFile, WholeFilesOfAnySizeAndFilesWithoutASize) {
  const std::string dir = fs::temp_directory_path().string() + "/curricullm_io_read";
  fs::remove_all(dir);
  std::string big(3 * 65536 + 17, '\0');
  for (size_t i = 0; i < big.size(); ++i) big[i] = static_cast<char>(i * 131 % 251);
  write_file_atomic(dir + "/big.bin", big);
  EXPECT_TRUE(read_file(dir + "/big.bin") == big);
  write_file_atomic(dir + "/empty", "");
  EXPECT_EQ(read_file(dir + "/empty"), "");
  const std::string status = read_file("/proc/self/status");  // fstat says 0 bytes
  EXPECT_EQ(status.rfind("Name:", 0), 0u) << status.substr(0, 40);
  EXPECT_NE(status.find("\nPid:"), std::string::npos);
  const std::string_view pieces[] = {"head|", "", big, "|tail"};
  write_file_atomic(dir + "/pieces.bin", pieces);
  EXPECT_TRUE(read_file(dir + "/pieces.bin") == "head|" + big + "|tail");
  EXPECT_FALSE(fs::exists(dir + "/pieces.bin.tmp." + std::to_string(::getpid())));
  try {
    read_file(dir + "/missing");
    ADD_FAILURE() << "no error";
  } catch (const std::exception& e) {
    EXPECT_STREQ(e.what(), ("cannot read " + dir + "/missing: No such file or directory").c_str());
  }
  try {
    read_file(dir);
    ADD_FAILURE() << "no error";
  } catch (const std::exception& e) {
    EXPECT_STREQ(e.what(), ("cannot read " + dir + ": is a directory, not a file").c_str());
  }
}

TEST(InputFileProblem, NamesWhatIsWrongWithoutOpeningSpecialFiles) {
  const std::string dir = fs::temp_directory_path().string() + "/curricullm_io_problem";
  fs::remove_all(dir);
  fs::create_directories(dir);
  write_file_atomic(dir + "/ok.txt", "x");
  EXPECT_EQ(input_file_problem(dir + "/ok.txt"), "");
  EXPECT_EQ(input_file_problem(dir), "is a directory, not a file");
  EXPECT_EQ(input_file_problem(dir + "/missing"), "no such file");
  EXPECT_EQ(input_file_problem("/dev/zero"), "not a regular file");
  ASSERT_EQ(::mkfifo((dir + "/fifo").c_str(), 0600), 0);
  EXPECT_EQ(input_file_problem(dir + "/fifo"), "not a regular file");  // and did not block
  EXPECT_EQ(input_file_problem(dir + "/ok.txt/below"), "Not a directory");
}

}  // namespace
}  // namespace curricullm
