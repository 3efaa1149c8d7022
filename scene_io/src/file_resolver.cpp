#include "vobj/scene_io/file_resolver.h"

#include <memory>

#include "vobj/io/load.h"

namespace vobj::scene_io {

render::SourceResolver fileResolver() {
  return [](const render::SourceSpec& s) -> std::shared_ptr<const Volume> {
    if (s.role == render::SourceSpec::Role::Labels && s.labelGrid)
      return std::make_shared<const Volume>(io::loadLabels(s.resolved, *s.labelGrid));
    return std::make_shared<const Volume>(io::loadOne(s.resolved, {s.seriesUid, s.timeIndex, s.stack, false}));
  };
}

render::LoadedScene loadScene(const std::filesystem::path& file) {
  return render::loadScene(file, fileResolver());
}

}  // namespace vobj::scene_io
