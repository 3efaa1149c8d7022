// writeFileAtomically: a write that fails or is killed leaves the previous file intact.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "write_checks.h"

namespace fs = std::filesystem;
using namespace vobj;

namespace {

// Files in dir other than keep: a temporary file left behind would show here.
int othersIn(const fs::path& dir, const fs::path& keep) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path() != keep;
  return n;
}

}  // namespace

TEST(AtomicFile, ReplacesTheFileAndLeavesNothingElse) {
  const fs::path d = test::freshTempDir("atomic_replace");
  const fs::path f = d / "scene.json";
  writeFileAtomically(f, "old");
  ::chmod(f.c_str(), 0640);
  writeFileAtomically(f, "new contents");
  EXPECT_EQ(test::fileBytes(f), "new contents");
  EXPECT_EQ(othersIn(d, f), 0);
  struct stat st {};
  ASSERT_EQ(::stat(f.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0640u) << "the replaced file's mode is kept";
  fs::remove_all(d);
}

TEST(AtomicFile, AWriterThatThrowsLeavesThePreviousFile) {
  const fs::path d = test::freshTempDir("atomic_throw");
  const fs::path f = d / "out.png";
  writeFileAtomically(f, "previous");
  EXPECT_THROW(writeFileAtomically(f,
                                   [](const fs::path& tmp) {
                                     std::ofstream(tmp) << "half";
                                     throw IoError("encoder failed", ErrorContext{tmp.string()});
                                   }),
               IoError);
  EXPECT_EQ(test::fileBytes(f), "previous");
  EXPECT_EQ(othersIn(d, f), 0) << "the temporary file is removed";
  fs::remove_all(d);
}

// The child process is killed (SIGKILL, no handler, no unwinding) in the middle of its write.
TEST(AtomicFile, AProcessKilledMidWriteLeavesThePreviousFile) {
  const fs::path d = test::freshTempDir("atomic_kill");
  const fs::path f = d / "volume.nii";
  const std::string previous(100000, 'p');
  writeFileAtomically(f, previous);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    writeFileAtomically(f, [](const fs::path& tmp) {
      std::ofstream out(tmp, std::ios::binary);
      out << std::string(50000, 'n');
      out.flush();
      ::raise(SIGKILL);
    });
    ::_exit(0);  // not reached
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  EXPECT_EQ(test::fileBytes(f), previous);
  fs::remove_all(d);
}

// A file size limit (RLIMIT_FSIZE, as a full disk) makes the write fail: a typed error naming the
// file, the previous file intact, no temporary file left.
TEST(AtomicFile, AFullDiskIsATypedErrorAndLeavesThePreviousFile) {
  const fs::path d = test::freshTempDir("atomic_full");
  const fs::path f = d / "image.npy";
  writeFileAtomically(f, "previous");
  EXPECT_EQ(test::writeWithFileSizeLimit(f, 4096, [&] { writeFileAtomically(f, std::string(100000, 'n')); }), 2)
      << "0: no error; 3: an error not naming the file";
  EXPECT_EQ(test::fileBytes(f), "previous");
  EXPECT_EQ(othersIn(d, f), 0);
  fs::remove_all(d);
}

TEST(AtomicFile, ALinkIsFollowedAndDevicesAreWrittenDirectly) {
  const fs::path d = test::freshTempDir("atomic_link");
  const fs::path real = d / "real.json";
  writeFileAtomically(real, "a");
  fs::create_symlink(real, d / "link.json");
  writeFileAtomically(d / "link.json", "b");
  EXPECT_TRUE(fs::is_symlink(d / "link.json"));
  EXPECT_EQ(test::fileBytes(real), "b");
  EXPECT_NO_THROW(writeFileAtomically("/dev/null", "discarded"));
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  EXPECT_THROW(writeFileAtomically(d, "x"), IoError);
  EXPECT_THROW(writeFileAtomically(d / "no-such-folder" / "x.png", "x"), IoError);
  fs::remove_all(d);
}

TEST(AtomicFile, AnOutputThatIsAnInputIsRefused) {
  const fs::path d = test::freshTempDir("atomic_refuse");
  writeFileAtomically(d / "in.nii", "x");
  fs::create_symlink(d / "in.nii", d / "alias.nii");
  try {
    refuseOutputOverInput(d / "." / "in.nii", {d / "other.nii", d / "in.nii"});
    FAIL() << "not refused";
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.context().path, (d / "." / "in.nii").string());
  }
  EXPECT_THROW(refuseOutputOverInput(d / "alias.nii", {d / "in.nii"}), ArgumentError);
  EXPECT_NO_THROW(refuseOutputOverInput(d / "out.nii", {d / "in.nii"}));
  EXPECT_NO_THROW(refuseOutputOverInput(d / "new.nii", {d / "new2.nii"}));
  fs::remove_all(d);
}
