#include "vobj/core/error.h"
#include "vobj/io/load.h"

namespace vobj::io {

Volume loadOne(const std::filesystem::path& path, const LoadRequest& request) {
  std::vector<Volume> v = load(path, request);
  if (v.empty()) throw IoError("no volume found", {path.string()});
  if (v.size() > 1)
    throw IoError("series has " + std::to_string(v.size()) + " time points: choose one with a time index",
                  {path.string()});
  return std::move(v.front());
}

}  // namespace vobj::io
