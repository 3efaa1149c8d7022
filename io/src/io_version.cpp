// Versions of the toolkits behind vobj::io, for `vobj about` and bug reports.
#include <dcmtk/dcmdata/dcuid.h>

#include <string>

namespace vobj::io {
std::string toolkitVersions() { return std::string("DCMTK ") + OFFIS_DCMTK_VERSION_STRING; }
}  // namespace vobj::io
