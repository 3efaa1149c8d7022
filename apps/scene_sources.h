#pragma once
// How the command line resolves scene-file sources: DICOM files and folders and NIfTI files
// through vobj::io::loadOne (one volume; a time series needs "time_index").
#include "vobj/render/scene_file.h"

namespace vobj::cli {

render::SourceResolver fileResolver();

}  // namespace vobj::cli
