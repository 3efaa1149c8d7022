#pragma once
// NIfTI-1 and NIfTI-2 reading and writing (.nii, .nii.gz, .hdr/.img pairs), 3D and 4D.
//
// Orientation rule (the one nibabel's get_best_affine uses; see docs/nifti.md):
//   1. sform_code > 0  -> the sform (srow_x/y/z), kept as a full affine (shear included);
//   2. else qform_code > 0 -> the qform (quaternion, qfac = pixdim[0], offsets, pixdim[1..3]);
//   3. else (both 0)   -> Analyze-style fallback diag(-dx, dy, dz), centred on the grid, plus a
//                         warning in metadata.warnings.
// When both forms are present and map the grid differently, the sform is used and a warning says
// by how much they disagree. NIfTI world space is RAS; worldFromVoxel is LPS (x and y negated).
// Spatial units: metres and micrometres are converted to mm; unknown units are taken as mm.
//
// Values: scl_slope == 0 or non-finite means "no scaling" (the NIfTI-1 standard). uint8, int16 and
// uint16 data keep their type with rescaleSlope/Intercept = scl_slope/scl_inter; int8 becomes
// int16; every other type (int32, uint32, int64, uint64, float32, float64) becomes float32 with the
// scaling applied and rescaleSlope/Intercept = 1/0.
// Time: a 4D file gives one Volume per time point, in order; timeValueMs = (toffset + t * pixdim[4])
// in the file's time unit converted to ms (seconds when the unit is unknown).
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "vobj/core/volume.h"

namespace vobj::io {

// Throws IoError naming the file when it is missing, truncated, not NIfTI (wrong magic, including
// Analyze 7.5 headers, whose orientation is undefined), has dimensions the data cannot hold,
// more than 4 dimensions (CIFTI, vector data), an unsupported datatype (complex, RGB), or a
// non-invertible orientation. The pixel bytes read are capped by the bytes actually present.
std::vector<Volume> readNifti(const std::filesystem::path& path);
// Time point `timeIndex` of the file alone: the voxels of the other time points are not read
// (skipped by a seek; a .nii.gz is decompressed up to it, not kept). ArgumentError naming the
// file when timeIndex is outside [0, time points).
Volume readNifti(const std::filesystem::path& path, int timeIndex);
// Time points whose voxels readNifti read in this process, over all files (tests show with it
// that a scene loads only the time points it shows).
std::uint64_t niftiTimePointsRead();

// A volume of a NIfTI file as readNifti would return it, without its voxels.
struct NiftiVolumeInfo {
  glm::ivec3 dims{0};
  VoxelType type = VoxelType::Float32;
  dmat4 worldFromVoxel{1.0};
  double rescaleSlope = 1.0, rescaleIntercept = 0.0;
  VolumeMetadata metadata;
};

// What readNifti would return, one entry per time point, from the header alone: the same checks
// of the header and of the file's size (the same IoErrors), the same geometry, type, rescale and
// metadata, and no voxel read (a .nii.gz is not decompressed past its header). `vobj info` uses it.
std::vector<NiftiVolumeInfo> readNiftiInfo(const std::filesystem::path& path);

struct NiftiWriteOptions {
  int version = 1;           // 1: NIfTI-1 (float32 geometry, read everywhere); 2: NIfTI-2 (double)
  int compressionLevel = 6;  // for .nii.gz, 1..9
};

// Writes one volume (3D) or a time series (4D, every volume with the same dims, type, rescale and
// worldFromVoxel). The name decides the layout: .nii, .nii.gz, or .hdr (with a .img beside it).
// The affine goes to the sform (code 1, scanner anatomical) exactly; the qform (code 1) holds its
// rotation and spacing when the affine has no shear, else qform_code is 0. Voxels are written in
// their stored type with scl_slope/scl_inter = rescaleSlope/Intercept. pixdim[4] is the time step
// from timeValueMs (ms) when every time point has one. Output is deterministic (no timestamps).
// Throws IoError naming the file when it cannot be written, ArgumentError for an empty or
// inconsistent series.
void writeNifti(const Volume& volume, const std::filesystem::path& path,
                const NiftiWriteOptions& options = {});
void writeNifti(std::span<const Volume> timePoints, const std::filesystem::path& path,
                const NiftiWriteOptions& options = {});

}  // namespace vobj::io
