#pragma once
// Shared by the libFuzzer targets (tests/fuzz/fuzz_*.cpp) and their replay in the normal suite.
// The readers take paths (DCMTK, nifticlib and libpng open files by name), so an input is written
// to a file of this process in /dev/shm (memory) or the temporary folder first.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace vobj::fuzz {

inline std::filesystem::path scratchDir() {
  static const std::filesystem::path dir = [] {
    if (const char* s = std::getenv("VOBJ_FUZZ_SCRATCH"); s && *s) {
      std::filesystem::create_directories(s);
      return std::filesystem::path(s);
    }
    const std::filesystem::path base =
        std::filesystem::is_directory("/dev/shm") ? std::filesystem::path("/dev/shm") : std::filesystem::temp_directory_path();
    std::filesystem::path d = base / ("vobj-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// Writes bytes to scratchDir()/name and returns its path.
inline std::filesystem::path writeScratch(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path p = scratchDir() / name;
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return p;
}

// Takes typed values off the front of the input; zeros once it runs out (a short input still
// describes a whole case, so every prefix is a valid case too).
class Bytes {
 public:
  Bytes(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  std::uint8_t u8() { return n_ ? (--n_, *d_++) : 0; }
  std::uint16_t u16() { return std::uint16_t(u8() | (u8() << 8)); }
  std::uint32_t u32() { return std::uint32_t(u16()) | (std::uint32_t(u16()) << 16); }
  // In [lo, hi].
  int range(int lo, int hi) { return lo + int(u32() % std::uint32_t(hi - lo + 1)); }
  double unit() { return double(u32()) / 4294967295.0; }           // [0, 1]
  double between(double lo, double hi) { return lo + (hi - lo) * unit(); }
  bool flag() { return u8() & 1; }
  std::size_t left() const { return n_; }
  std::string_view rest() { return {reinterpret_cast<const char*>(d_), n_}; }

 private:
  const std::uint8_t* d_;
  std::size_t n_;
};

}  // namespace vobj::fuzz

// Every target: returns 0, throws nothing but what the oracle calls a bug (it aborts then).
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

// An oracle violation: what a libFuzzer run reports as a crash, and a replay test as a failure.
#define VOBJ_FUZZ_CHECK(cond, what)                                                    \
  do {                                                                                 \
    if (!(cond)) {                                                                     \
      std::fprintf(stderr, "fuzz oracle failed: %s (%s) at %s:%d\n", #cond, (what), __FILE__, __LINE__); \
      std::abort();                                                                    \
    }                                                                                  \
  } while (0)
