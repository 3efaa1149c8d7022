#pragma once
// How the front ends resolve the file sources of a scene file: DICOM files and folders and NIfTI
// files through vobj::io::loadOne (one volume: a time series needs "time_index", a folder of
// several series "series_uid"). Label volumes through vobj::io::loadLabels: NIfTI and DICOM label
// images as they are, a DICOM SEG mapped onto the source volume's grid.
#include <filesystem>

#include "vobj/render/scene/scene_file.h"

namespace vobj::scene_io {

render::SourceResolver fileResolver();

// loadScene with fileResolver().
render::LoadedScene loadScene(const std::filesystem::path& file);

}  // namespace vobj::scene_io
