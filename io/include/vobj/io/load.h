#pragma once
// One entry point for every loader: a path in, volumes in patient LPS mm out.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "vobj/core/volume.h"

namespace vobj::io {

struct LoadRequest {
  std::string seriesUid;          // SeriesInstanceUID to pick; "" when the path holds one series
  std::optional<int> timeIndex;   // one time point of a time series; all of them when empty
  // One stack of a series with several (other orientation or size, DicomSeries::stack); the
  // largest when empty.
  std::optional<int> stack;
  bool allowAmbiguous = false;    // DicomGroupOptions::allowAmbiguous
};

// Volumes at `path` (a NIfTI file, a DICOM file, a DICOMDIR or a folder), one per time point, in
// time order. .nii / .nii.gz / .hdr go to readNifti; a DICOM SEG file is read onto the grid of the
// series it segments, found under its folder (readDicomSeg); everything else is scanned as DICOM
// (SEG files among them are left out as problems: they are no images).
// Throws IoError / DicomError (with path and tag) when nothing loadable is found or the request is
// ambiguous (several series and no seriesUid: the message lists the series UIDs and descriptions;
// repeated slice positions that no key tells apart: the message names two files).
std::vector<Volume> load(const std::filesystem::path& path, const LoadRequest& request = {});

// Exactly one volume at `path`: as load(), and an IoError naming the path when the request
// leaves several time points (the message says to choose one with a time index).
Volume loadOne(const std::filesystem::path& path, const LoadRequest& request = {});

// The label volume of an image whose voxels lie on `grid` (a scene source's label_path, vobj scene
// ghost --labels): a DICOM SEG is mapped onto grid's voxels (readDicomSeg, dicom_seg.h: typed
// errors for frames off the grid, another series, overlapping segments); a NIfTI or DICOM label
// image is read as loadOne reads it (the caller checks that it lies on the grid).
Volume loadLabels(const std::filesystem::path& path, const Volume& grid);

// True for names the NIfTI reader takes (.nii, .nii.gz, .hdr), compared case-insensitively.
bool isNiftiPath(const std::filesystem::path& path);

}  // namespace vobj::io
