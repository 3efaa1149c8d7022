#pragma once
// The CT/PET fusion scene of `vobj scene fusion` (cmd_scene.cpp), also measured by
// `vobj bench accuracy`: CT bone and faint soft tissue in HU, the PET in SUV with hot iron,
// intermixed or as a maximum intensity projection, placed by ctFromPet. The PET source's values
// must be SUV. Defined only in builds with io/ and render/.
#include <memory>

#include "vobj/core/affine.h"
#include "vobj/render/scene/scene.h"

namespace vobj::apps {

render::Scene fusionScene(std::shared_ptr<render::DataSource> ct, std::shared_ptr<render::DataSource> pet,
                          const dmat4& ctFromPet, bool mip);

}  // namespace vobj::apps
