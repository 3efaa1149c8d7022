#pragma once
// Segmentations made from a volume's values, for scene builders (`vobj scene ghost --threshold`):
// the region a person means by "the bone" or "the contrast-filled vessels" is a threshold range
// and its largest connected pieces. Computed with ITK (connected components, relabelled by size).
#include <cstdint>
#include <vector>

#include "vobj/core/volume.h"

namespace vobj::io {

struct ThresholdRegions {
  Volume labels;                        // uint8 on the volume's grid: k for the k-th largest piece, 0 elsewhere
  std::vector<std::int64_t> voxels;     // voxels of each kept piece, largest first
  std::int64_t components = 0;          // pieces found in the range before keeping `keep`
};

// Voxels whose physical value lies in [lo, hi], split into face-connected pieces (6-neighbourhood);
// the `keep` largest (1 to 255) are labelled 1, 2, ... by decreasing size. Throws ArgumentError when
// lo > hi, keep is out of range or no voxel lies in the range.
ThresholdRegions thresholdRegions(const Volume& volume, double lo, double hi, int keep = 1);

}  // namespace vobj::io
