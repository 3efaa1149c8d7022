#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace vobj::render {

// Counters every renderer reports (`vobj render --stats`).
struct RenderStats {
  std::uint64_t rays = 0;
  std::uint64_t samples = 0;       // object samples taken (one per object per grid point visited)
  std::uint64_t monoSamples = 0;   // segmented renderer: samples in mono-object segments
  std::uint64_t multiSamples = 0;  // samples in multi-object segments (reference: all)
  std::uint64_t earlyTerminations = 0;
  std::vector<std::uint64_t> samplesPerObject;           // by scene object index
  std::vector<std::pair<std::string, double>> counters;  // renderer-specific extras
  std::vector<std::pair<std::string, double>> phaseMs;   // wall time per phase
  double totalMs = 0.0;
};

}  // namespace vobj::render
