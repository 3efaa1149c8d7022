#pragma once
// Where tests find data. Real studies (../shared/data) and gathered public files
// (sample_data/out) are optional: tests that need them call VOBJ_REQUIRE_DIR, which skips with a
// message when the folder is absent.
#include <cstdlib>
#include <filesystem>
#include <string>

namespace vobj::test {

// The environment variable when set, else the folder CMake configured (compile definitions set by
// vobj_add_test), so a test run by hand finds the same data as under ctest.
inline std::filesystem::path envDir(const char* name, const char* configured) {
  const char* v = std::getenv(name);
  return std::filesystem::path(v && *v ? v : configured);
}
inline std::filesystem::path envDir(const char* name) { return envDir(name, ""); }
inline std::filesystem::path sharedData(const std::string& sub = "") {
  return envDir("VOBJ_SHARED_DATA_DIR", VOBJ_TEST_SHARED_DATA_DIR) / sub;
}
inline std::filesystem::path sampleData(const std::string& sub = "") {
  return envDir("VOBJ_SAMPLE_DATA_DIR", VOBJ_TEST_SAMPLE_DATA_DIR) / sub;
}
inline std::filesystem::path binaryDir(const std::string& sub = "") {
  return envDir("VOBJ_BINARY_DIR", VOBJ_TEST_BINARY_DIR) / sub;
}

}  // namespace vobj::test

#define VOBJ_REQUIRE_DIR(path)                                                              \
  do {                                                                                      \
    if (!std::filesystem::exists(path))                                                     \
      GTEST_SKIP() << "data folder absent: " << (path) << " (see ../shared/data/README.md " \
                   << "or run sample_data/gather)";                                         \
  } while (0)
