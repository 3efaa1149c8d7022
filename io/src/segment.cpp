#include "vobj/io/segment.h"

#include <cmath>
#include <string>

#include <itkConnectedComponentImageFilter.h>
#include <itkImage.h>
#include <itkRelabelComponentImageFilter.h>

#include "vobj/core/error.h"

namespace vobj::io {

ThresholdRegions thresholdRegions(const Volume& v, double lo, double hi, int keep) {
  if (!(lo <= hi)) throw ArgumentError("threshold range " + std::to_string(lo) + " to " + std::to_string(hi) + " is empty");
  if (keep < 1 || keep > 255) throw ArgumentError("keep 1 to 255 pieces, not " + std::to_string(keep));
  using Mask = itk::Image<unsigned char, 3>;
  using Components = itk::Image<std::uint32_t, 3>;
  const glm::ivec3 n = v.dims();
  // Voxel index space only: the pieces do not depend on spacing or orientation.
  auto mask = Mask::New();
  Mask::RegionType region;
  region.SetSize({{itk::SizeValueType(n.x), itk::SizeValueType(n.y), itk::SizeValueType(n.z)}});
  mask->SetRegions(region);
  mask->Allocate();
  unsigned char* m = mask->GetBufferPointer();
  std::int64_t inside = 0;
  for (std::int64_t i = 0; i < v.voxelCount(); ++i) {
    const double x = v.storedValue(std::size_t(i)) * v.rescaleSlope + v.rescaleIntercept;
    m[i] = x >= lo && x <= hi ? 1 : 0;  // NaN is outside
    inside += m[i];
  }
  if (inside == 0)
    throw ArgumentError("no voxel has a value from " + std::to_string(lo) + " to " + std::to_string(hi) +
                        " (the volume's values are " + std::to_string(v.valueRange().first) + " to " +
                        std::to_string(v.valueRange().second) + ")");
  auto cc = itk::ConnectedComponentImageFilter<Mask, Components>::New();
  cc->SetInput(mask);
  cc->FullyConnectedOff();
  auto relabel = itk::RelabelComponentImageFilter<Components, Components>::New();  // 1 = largest
  relabel->SetInput(cc->GetOutput());
  relabel->Update();
  ThresholdRegions out{Volume(n, VoxelType::UInt8, v.worldFromVoxel()), {}, std::int64_t(relabel->GetNumberOfObjects())};
  const std::uint32_t* c = relabel->GetOutput()->GetBufferPointer();
  auto labels = out.labels.voxels<std::uint8_t>();
  for (std::int64_t i = 0; i < v.voxelCount(); ++i) labels[std::size_t(i)] = c[i] >= 1 && c[i] <= std::uint32_t(keep) ? std::uint8_t(c[i]) : 0;
  const auto& sizes = relabel->GetSizeOfObjectsInPixels();
  for (std::size_t k = 0; k < sizes.size() && k < std::size_t(keep); ++k) out.voxels.push_back(std::int64_t(sizes[k]));
  out.labels.metadata = v.metadata;
  out.labels.metadata.modality = "SEG";
  out.labels.metadata.valueUnit = "";
  out.labels.metadata.suvFactor.reset();
  return out;
}

}  // namespace vobj::io
