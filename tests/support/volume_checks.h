#pragma once
// Small assertions on loaded volumes shared by the io suites.
#include <string>

#include "vobj/core/volume.h"

namespace vobj::test {

// True when some warning of the volume contains `word`.
inline bool hasWarning(const VolumeMetadata& md, const std::string& word) {
  for (const auto& w : md.warnings)
    if (w.find(word) != std::string::npos) return true;
  return false;
}

}  // namespace vobj::test
