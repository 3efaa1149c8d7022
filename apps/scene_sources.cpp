#include "scene_sources.h"

#include <memory>

#include "vobj/io/load.h"

namespace vobj::cli {

render::SourceResolver fileResolver() {
  return [](const render::SourceSpec& s) -> std::shared_ptr<const Volume> {
    return std::make_shared<const Volume>(io::loadOne(s.resolved, {s.seriesUid, s.timeIndex}));
  };
}

}  // namespace vobj::cli
