#include "vobj/core/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <string>

#include "vobj/core/error.h"

namespace vobj {
namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const fs::path& target, const std::string& what, int err) {
  throw IoError(what + (err ? std::string(": ") + std::strerror(err) : std::string()), ErrorContext{target.string()});
}

// A name no other writer uses: this process's id, a per-process counter and a random number.
// Kept short of NAME_MAX however long the target's name is.
fs::path temporaryName(const fs::path& target, unsigned attempt) {
  static std::atomic<unsigned> counter{0};
  thread_local std::mt19937 random(std::random_device{}());
  const std::string name = target.filename().string().substr(0, 160);
  return target.parent_path() / ("." + name + ".tmp-" + std::to_string(::getpid()) + "-" +
                                 std::to_string(counter++) + "-" + std::to_string(random() % 100000u) +
                                 std::to_string(attempt));
}

void syncFolder(const fs::path& folder) {
  // Makes the rename itself durable. Some file systems refuse fsync on a folder: nothing is lost
  // then but the durability of the rename, so errors are ignored.
  const int fd = ::open(folder.empty() ? "." : folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    (void)::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

void writeFileAtomically(const fs::path& requested, const std::function<void(const fs::path& tmp)>& write) {
  fs::path target = requested;
  std::error_code ec;
  if (fs::is_symlink(target, ec)) {
    const fs::path resolved = fs::canonical(target, ec);
    if (!ec) target = resolved;
  }
  const fs::file_status st = fs::status(target, ec);
  if (fs::exists(st) && !fs::is_regular_file(st)) {
    if (fs::is_directory(st)) fail(requested, "is a folder, not a file", 0);
    write(target);  // a device or a pipe: there is no previous content to keep
    return;
  }
  struct stat previous {};
  const bool replacing = ::stat(target.c_str(), &previous) == 0;

  fs::path tmp;
  int fd = -1;
  for (unsigned attempt = 0; fd < 0; ++attempt) {
    tmp = temporaryName(target, attempt);
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && (errno != EEXIST || attempt > 100)) fail(requested, "cannot create a file in its folder", errno);
  }
  if (replacing) (void)::fchmod(fd, previous.st_mode & 07777);
  ::close(fd);

  try {
    write(tmp);
    fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail(requested, "the file just written vanished", errno);
    if (::fsync(fd) != 0) {
      const int err = errno;
      ::close(fd);
      fail(requested, "cannot flush the file to disk", err);
    }
    ::close(fd);
    if (::rename(tmp.c_str(), target.c_str()) != 0) fail(requested, "cannot replace the file", errno);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  syncFolder(target.parent_path());
}

void writeFileAtomically(const fs::path& target, std::string_view bytes) {
  writeFileAtomically(target, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) fail(target, "cannot open for writing", errno);
    out.write(bytes.data(), std::streamsize(bytes.size()));
    out.flush();
    if (!out) fail(target, "write failed (disk full or a file size limit?)", errno);
  });
}

void refuseOutputOverInput(const fs::path& output, const std::vector<fs::path>& inputs) {
  std::error_code ec;
  const fs::path out = fs::weakly_canonical(output, ec);
  for (const fs::path& in : inputs) {
    if (in.empty()) continue;
    std::error_code e1;
    const bool same = fs::equivalent(output, in, e1) ||
                      (!out.empty() && out == fs::weakly_canonical(in, e1));
    if (same)
      throw ArgumentError("is the same file as the input " + in.string() + ": refusing to overwrite it",
                          ErrorContext{output.string()});
  }
}

}  // namespace vobj
