// Packet kernels of the segmented renderer (mono_packet.h): what of an object they read. The
// kernels and the choice of target are in packet_kernel.cpp.
#include "kernels/mono_packet.h"

#include <algorithm>

#include "vobj/render/accel/bricked_volume.h"
#include "vobj/render/accel/gradient_records.h"

namespace vobj::render::detail {

bool packetObject(const PreparedObject& o, const BrickedVolume& bricked, const ObjectVisibility& vis,
                  bool skipEmpty, const FrameLights& lights, int lanes, PacketObject& out) {
  if (lanes < 4 || lanes > 32) return false;
  out.lanes = lanes;
  if (o.regions.empty() || o.regions.size() > 65535) return false;
  if (bricked.offX32() == nullptr || bricked.byteSize() >= (std::size_t(1) << 31)) return false;
  if (lights.lights.size() > 8) return false;
  out.regions.clear();
  for (const PreparedRegion& r : o.regions) {
    const float s = r.material.shininess;
    if (!(s >= 0.0f && s <= 1024.0f) || s != float(int(s))) return false;
    PacketObject::Region pr;
    pr.table = r.table.entries();
    pr.tableSize = r.table.size();
    pr.tableLo = r.table.domainLo();
    pr.tableScale = r.table.scale();
    pr.material = r.material;
    pr.transfer = &r.table;
    pr.preIntegrated = r.preIntegrated.get();
    if (pr.tableSize < 2) {  // an empty table: lookup() gives 0; a two-entry zero table does too
      static const glm::vec4 transparent[2] = {glm::vec4(0.0f), glm::vec4(0.0f)};
      pr.table = transparent;
      pr.tableSize = 2;
      pr.tableLo = 0.0f;
      pr.tableScale = 0.0f;
    }
    out.regions.push_back(pr);
  }
  out.labelled = o.labels != nullptr;
  if (out.labelled) {
    const glm::ivec3 d = o.labelAccess.dims;
    if (double(d.x) * d.y * d.z >= double(1u << 31)) return false;
    out.labels = o.labelAccess;
    out.regionOfLabel = o.regionOfLabel.data();
    out.regionOfLabelSize = int(std::min<std::size_t>(o.regionOfLabel.size(), std::size_t(1) << 30));
  }
  out.type = bricked.type();
  out.voxels = bricked.data<std::byte>();
  const int b3 = 1 << (3 * bricked.brickShift());
  out.brickStride = {b3, bricked.bricks().x * b3, bricked.bricks().x * bricked.bricks().y * b3};
  out.dims = bricked.dims();
  out.leafBits = vis.leafBits();
  out.leafShift = vis.leafShift;
  out.leafNodes = vis.leafNodes;
  out.skip = skipEmpty;
  out.brickShift = bricked.brickShift();
  out.records = nullptr;
  out.slope = o.rescaleSlope;
  out.icpt = o.rescaleIntercept;
  out.shading = o.shading;
  out.preIntegrated = o.preIntegrated;
  out.gradientToWorld = o.gradientToWorld;
  out.lights = &lights;
  return true;
}

void useRecords(PacketObject& out, const GradientRecords& records) {
  out.records = records.data();  // null when not available
  out.recordsUnsigned = records.unsignedValue();
}

}  // namespace vobj::render::detail
