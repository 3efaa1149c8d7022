#pragma once
// Where tests find data. Real studies (../shared/data) and gathered public files
// (sample_data/out) are optional: tests that need them call VOBJ_REQUIRE_DIR, which skips with a
// message when the folder is absent.
#include <cstdlib>
#include <filesystem>
#include <string>

namespace vobj::test {

inline std::filesystem::path envDir(const char* name) {
  const char* v = std::getenv(name);
  return v ? std::filesystem::path(v) : std::filesystem::path();
}
inline std::filesystem::path sharedData(const std::string& sub = "") {
  return envDir("VOBJ_SHARED_DATA_DIR") / sub;
}
inline std::filesystem::path sampleData(const std::string& sub = "") {
  return envDir("VOBJ_SAMPLE_DATA_DIR") / sub;
}

}  // namespace vobj::test

#define VOBJ_REQUIRE_DIR(path)                                                              \
  do {                                                                                      \
    if (!std::filesystem::exists(path))                                                     \
      GTEST_SKIP() << "data folder absent: " << (path) << " (see ../shared/data/README.md " \
                   << "or run sample_data/gather)";                                         \
  } while (0)
