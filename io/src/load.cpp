// load(): dispatch between NIfTI and DICOM.
#include "vobj/io/load.h"

#include <algorithm>
#include <cctype>

#include "vobj/core/error.h"
#if __has_include("vobj/io/nifti.h")
#include "vobj/io/nifti.h"
#define VOBJ_IO_HAVE_NIFTI 1
#endif

namespace vobj::io {

bool isNiftiPath(const std::filesystem::path& path) {
  std::string name = path.filename().string();
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  auto ends = [&](const std::string& s) { return name.size() >= s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0; };
  return ends(".nii") || ends(".nii.gz") || ends(".hdr");
}

std::vector<Volume> load(const std::filesystem::path& path, const LoadRequest& request) {
  (void)request;
  if (!std::filesystem::exists(path)) throw IoError("no such file or folder", ErrorContext{path.string(), "", ""});
  if (isNiftiPath(path) && std::filesystem::is_regular_file(path)) {
#ifdef VOBJ_IO_HAVE_NIFTI
    return readNifti(path);
#else
    throw IoError("NIfTI reader not built", ErrorContext{path.string(), "", ""});
#endif
  }
  throw IoError("DICOM loading not implemented yet", ErrorContext{path.string(), "", ""});
}

}  // namespace vobj::io
