#pragma once
// Transfer-function presets by modality and unit, and the value histogram the viewer's
// transfer-function editor draws. Shared by the viewer and the scene builders (vobj scene fusion),
// so a built scene and an object opened in the viewer start from the same functions.
#include <cstdint>
#include <string>
#include <vector>

#include "vobj/core/volume.h"
#include "vobj/render/scene/scene.h"
#include "vobj/render/scene/transfer_function.h"

namespace vobj::render {

// Counts of a volume's physical values (Volume::value) in `bins` equal bins over [lo, hi], the
// finite minimum and maximum. NaN and infinite voxels are counted in `nonFinite`, never binned.
struct Histogram {
  double lo = 0.0, hi = 0.0;
  std::vector<std::uint64_t> counts;
  std::uint64_t nonFinite = 0;
  // The value below which `fraction` of the binned voxels lie (bin resolution).
  double percentile(double fraction) const;
  // log(1 + count) of each bin over log(1 + largest count): the editor's log scale in [0, 1].
  std::vector<double> logScaled() const;
};
Histogram computeHistogram(const Volume& volume, int bins = 256);
// The histogram of a source's volume, computed once and cached with the source's derived data.
const Histogram& histogramOf(const DataSource& source);

struct Preset {
  std::string name;      // "CT bone", "PET hot iron", ...
  std::string modality;  // "CT", "PT", "MR" or "" (any)
  std::string unit;      // the unit its values are in: "HU", "SUV", "" (scaled to the histogram)
};
// Every preset, CT in HU first (bone, soft tissue, lung, vessels, fusion context), then PET in SUV (hot iron,
// rainbow), then MR and a generic ramp.
const std::vector<Preset>& presets();
// The presets that fit a volume of this modality (DICOM Modality; "PT" for PET), best first; the
// generic ones come last. Never empty.
std::vector<Preset> presetsFor(const std::string& modality);
// The preset's transfer function. Presets in HU or SUV have fixed values; the others are placed
// on the histogram's 1st-99th percentile range (MR intensities have no absolute scale). A PET
// volume stored in Bq/ml is handled by `suvFactor` (value * suvFactor = SUV; 1 when the values
// are SUV already): the function's values are SUV / suvFactor. Throws ArgumentError for an
// unknown name.
TransferFunction makePreset(const std::string& name, const Histogram& histogram, double suvFactor = 1.0);
// The first preset of presetsFor(volume's modality) for `volume`.
TransferFunction defaultTransfer(const Volume& volume, const Histogram& histogram);

}  // namespace vobj::render
