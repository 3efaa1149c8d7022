#pragma once
// Transparent huge pages for the bricked voxels (internal). A 2 MiB huge page is zeroed and
// committed whole at its first touch, so it pays only where most of its bricks are filled: a
// source shown whole (the eager layout, BrickedVolume::holdAllVoxels) gets them everywhere, a
// lazily filled one only in the 2 MiB chunks of its layout where a frame needs at least half of
// the bricks. Elsewhere, a few needed bricks per chunk would commit (and zero) the whole chunk:
// on the 5 cardiac phases of `vobj bench first-image`, whose visible bricks are scattered, a
// third of a gigabyte more than the bricks hold.
#include <cstdint>
#include <vector>

#include "vobj/render/accel/brick_slots.h"

namespace vobj::render::detail {

// Advises huge pages (Linux MADV_HUGEPAGE; nothing elsewhere) for every 2 MiB-aligned chunk of
// `slots` in which at least half of the bricks are `wanted` (wanted[b] != 0; null: all are).
void adviseHugePages(const BrickSlots& slots, const std::vector<std::uint8_t>* wanted);

}  // namespace vobj::render::detail
