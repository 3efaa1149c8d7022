#pragma once
// A JSON sidecar in the form dcm2niix writes beside its NIfTI files (BIDS field names, seconds),
// so tools that read dcm2niix's sidecars read ours. Fields come from Volume metadata: Modality,
// Manufacturer, SeriesDescription, SeriesNumber, ImageType, EchoTime, RepetitionTime,
// ImageOrientationPatientDICOM, ConversionSoftware; for a series of several volumes the fourth
// dimension: FourthDimension ("time", "phase", "echo", "b-value", "frame type", "index"),
// FourthDimensionKey (the DICOM key that told the volumes apart) and FourthDimensionValues (s for
// time and phase, EchoTime in s for echo, s/mm^2 for b-value, ImageType strings, else the index),
// plus DiffusionGradients for b-values. See docs/dicom.md.
#include <filesystem>
#include <span>

#include "vobj/core/volume.h"

namespace vobj::io {

// "out.nii.gz" -> "out.json" (also .nii and .hdr).
std::filesystem::path sidecarPath(const std::filesystem::path& niftiPath);

// Writes the sidecar of `volumes` (one NIfTI's time points) to `jsonPath`. Throws IoError naming
// the file when it cannot be written, ArgumentError for no volumes.
void writeBidsSidecar(std::span<const Volume> volumes, const std::filesystem::path& jsonPath);

}  // namespace vobj::io
