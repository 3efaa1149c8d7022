#include "vobj/render/scene/scene.h"

#include "vobj/core/error.h"

namespace vobj::render {

DataSource::DataSource(std::string id, std::shared_ptr<const Volume> volume, std::shared_ptr<const Volume> labels)
    : id_(std::move(id)), volume_(std::move(volume)), labels_(std::move(labels)) {
  if (!volume_) throw ArgumentError("data source '" + id_ + "' has no volume");
  if (labels_) {
    if (labels_->dims() != volume_->dims())
      throw ArgumentError("data source '" + id_ + "': label volume dimensions differ from the volume's");
    if (labels_->type() == VoxelType::Float32)
      throw ArgumentError("data source '" + id_ + "': label volume must hold integers");
  }
}

}  // namespace vobj::render
