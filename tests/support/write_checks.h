#pragma once
// Runs a write in a child process that cannot finish it: its file size limit (RLIMIT_FSIZE) is
// set below what the write needs, as a full disk would stop it. The parent then checks that the
// previous file is intact and that nothing else was left beside it.
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <algorithm>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"

namespace vobj::test {

// A new empty folder under the temporary folder, named after the test and this process.
inline std::filesystem::path freshTempDir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("vobj_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline std::string fileBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// 2: write threw an IoError whose message starts with target; 0: it returned; 3: another error;
// -1: the child did not exit normally. The child runs one thread: an OpenMP thread pool the
// parent started does not survive fork(), and waiting on it would hang.
inline int writeWithFileSizeLimit(const std::filesystem::path& target, rlim_t limitBytes,
                                  const std::function<void()>& write) {
  const pid_t child = ::fork();
  if (child == 0) {
    ::signal(SIGXFSZ, SIG_IGN);  // the write fails with EFBIG instead of killing the process
    const rlimit lim{limitBytes, limitBytes};
    ::setrlimit(RLIMIT_FSIZE, &lim);
    setDefaultThreadCount(1);
    int code = 0;
    try {
      write();
    } catch (const IoError& e) {
      code = std::string(e.what()).rfind(target.string(), 0) == 0 ? 2 : 3;
    } catch (...) {
      code = 3;
    }
    ::_exit(code);
  }
  int status = 0;
  if (child < 0 || ::waitpid(child, &status, 0) != child || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

// Names of the entries of folder, sorted: a temporary file left behind shows here.
inline std::string folderListing(const std::filesystem::path& folder) {
  std::string all;
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(folder)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  for (const auto& n : names) all += n + " ";
  return all;
}

}  // namespace vobj::test
