#pragma once
// The V-Object scene model (Grimm et al. 2004, section 3). A Scene is plain data: building,
// editing and animating it touch no voxel. Renderers derive what they need per frame.
#include <any>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <typeindex>
#include <unordered_map>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/core/affine.h"
#include "vobj/core/volume.h"
#include "vobj/render/kernels/pre_integration.h"
#include "vobj/render/scene/transfer_function.h"

namespace vobj::render {

// A shared, immutable volumetric data source: a Volume and an optional label volume on the same
// grid (integer voxel type; label 0 is "unlabelled"). Several V-Objects may use one DataSource.
// Derived data (bricks, min/max octrees, ...) is built once, on first use, and shared by every
// object and every frame: derived<T>(key, build) returns the cached T or builds it exactly once,
// also when called from several threads.
class DataSource {
 public:
  // Throws ArgumentError when labels are not on the volume's grid or not of an integer type.
  DataSource(std::string id, std::shared_ptr<const Volume> volume, std::shared_ptr<const Volume> labels = nullptr);

  const std::string& id() const { return id_; }
  const Volume& volume() const { return *volume_; }
  const std::shared_ptr<const Volume>& volumePtr() const { return volume_; }
  const Volume* labels() const { return labels_.get(); }

  // Whether a renderer may keep this source's voxels in its bricked layout alone when that layout
  // needs nearly all of them (Volume::moveVoxelsOut: they come back on any later read). Only for
  // processes in which nothing keeps a pointer into the voxels across a render: `vobj render`
  // sets it; off by default.
  bool singleCopy() const { return singleCopy_; }
  void setSingleCopy(bool on) { singleCopy_ = on; }

  template <class T>
  const T& derived(const std::string& key, const std::function<T()>& build) const {
    std::shared_ptr<const void> slot;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& entry = derived_[{std::type_index(typeid(T)), key}];
      if (!entry.once) entry.once = std::make_shared<Slot>();
      slot = entry.once;
    }
    auto* s = const_cast<Slot*>(static_cast<const Slot*>(slot.get()));
    std::call_once(s->flag, [&] {
      std::shared_ptr<const void> built = std::make_shared<T>(build());
      std::lock_guard<std::mutex> lock(mutex_);  // find() reads value under the lock
      s->value = std::move(built);
      ++buildCount_;
    });
    return *std::static_pointer_cast<const T>(s->value);
  }
  // The derived T of `key` when it was built already, else null (builds nothing).
  template <class T>
  const T* find(const std::string& key) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = derived_.find({std::type_index(typeid(T)), key});
    if (it == derived_.end() || !it->second.once || !it->second.once->value) return nullptr;
    return static_cast<const T*>(it->second.once->value.get());
  }
  // How many derived structures were built so far (tests count rebuilds with it).
  std::uint64_t derivedBuildCount() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return buildCount_;
  }

 private:
  struct Slot {
    std::once_flag flag;
    std::shared_ptr<const void> value;
  };
  struct Entry {
    std::shared_ptr<Slot> once;
  };
  struct KeyHash {
    std::size_t operator()(const std::pair<std::type_index, std::string>& k) const {
      return k.first.hash_code() ^ (std::hash<std::string>()(k.second) * 31u);
    }
  };
  std::string id_;
  std::shared_ptr<const Volume> volume_;
  std::shared_ptr<const Volume> labels_;
  bool singleCopy_ = false;
  mutable std::mutex mutex_;
  mutable std::unordered_map<std::pair<std::type_index, std::string>, Entry, KeyHash> derived_;
  mutable std::uint64_t buildCount_ = 0;
};

// Blinn-Phong material. Colour = emissive + tf.rgb * (ambient + diffuse * sum(N.L * I))
//                                 + specular * sum((N.H)^shininess * I).
struct Material {
  float ambient = 0.3f;
  float diffuse = 0.7f;
  float specular = 0.2f;
  float shininess = 32.0f;
  glm::vec3 emissive{0.0f};
};

// Half-space {x : dot(normal, x) <= offset} in object space (the source's patient space, before
// worldFromObject), so a region of interest moves with its object. `normal` is the outward
// normal of the kept region; it need not be unit length (offset is scaled with it).
struct ClipPlane {
  dvec3 normal{0.0, 0.0, 1.0};
  double offset = 0.0;
};

// A labelled region of the source with its own classification and material.
struct Region {
  int label = 0;
  TransferFunction transfer;
  Material material;
};

// How an object's samples along a ray become its contribution. Dvr: each sample is classified,
// shaded and composited (Eq. 1). Mip: the sample of largest value on the object's part of the ray
// (its whole intersect() interval, first one in depth order on ties) is its only contribution,
// classified with the transfer function's alpha as is (not corrected for the step: it is the
// opacity of the one projected sample) and composited at that sample's depth, in scene order with
// the other objects defined there. So a PET MIP inside a shaded CT is occluded by the CT in front
// of its maximum and covers what lies behind it.
enum class Compositing { Dvr, Mip };

// A V-Object: a DataSource, per-region transfer functions and materials, a convex region of
// interest, an affine transform, visibility. Samples of the source are taken at
// voxelFromWorld = inverse(worldFromObject * source.worldFromVoxel).
struct VObject {
  std::string id;
  std::shared_ptr<const DataSource> source;
  TransferFunction transfer;  // for labels not listed in `regions` (all voxels when unlabelled)
  Material material;
  std::vector<Region> regions;
  bool shading = true;
  std::vector<ClipPlane> clipPlanes;
  dmat4 worldFromObject{1.0};
  bool visible = true;
  Compositing compositing = Compositing::Dvr;

  dmat4 worldFromVoxel() const { return worldFromObject * source->volume().worldFromVoxel(); }
};

struct Camera {
  enum class Projection { Perspective, Orthographic };
  Projection projection = Projection::Perspective;
  dvec3 position{0.0, -500.0, 0.0};
  dvec3 target{0.0};
  dvec3 up{0.0, 0.0, 1.0};
  double fovDegrees = 30.0;  // vertical, perspective
  double heightMm = 300.0;   // vertical extent of the view, orthographic
};

struct Light {
  enum class Type { Headlight, Directional };
  Type type = Type::Headlight;
  dvec3 direction{0.0, 0.0, -1.0};  // world direction the light travels (directional lights)
  glm::vec3 color{1.0f};
  float intensity = 1.0f;
};

// A level of detail: a frame with fewer rays and fewer samples per ray, for frames that must come
// fast (the viewer's frames while the camera moves). level_of_detail.h renders a scene at one.
struct LevelOfDetail {
  int pixelSize = 1;       // one ray per pixelSize x pixelSize pixels, upsampled bilinearly
  double stepScale = 1.0;  // sample step stepMm * stepScale, opacity corrected (invariant 3)
  bool operator==(const LevelOfDetail&) const = default;
};

struct RenderSettings {
  int width = 512;
  int height = 512;
  double stepMm = 0.5;         // sample distance along every ray, world millimetres (validate.h)
  double opacityUnitMm = 1.0;  // thickness the transfer functions' alpha refers to
  float earlyTermination = 0.99f;  // a ray stops once its opacity reaches this
  // The first and last sample of each object's interval stand for the exact length from the
  // boundary (object box, clip planes), their opacity corrected for it (exact_boundaries.h).
  bool exactBoundaries = false;
  // Pre-integrated transfer functions (pre_integration.h): each sample's colour and opacity are
  // those of the step's linear value ramp from its front to its back value, not of one value.
  bool preIntegration = false;
  int preIntegrationSize = PreIntegrationTable::defaultSize;  // entries per axis of its tables
  int threads = 0;                 // 0: vobj::defaultThreadCount()
  // The level of detail of frames while the camera moves (`vobj bench interaction` measures each
  // level's time and error on the ACRIN CT/PET fusion: docs/performance.md, "Interaction").
  LevelOfDetail interaction{3, 1.0};
  // Wall time a frame while the camera moves is held to: the viewer coarsens the pixel size of
  // those frames past interaction.pixelSize when they take longer, and refines it back down to
  // interaction.pixelSize when they are well within (InteractiveDetail, level_of_detail.h). 0 keeps
  // the level fixed at `interaction`.
  double interactionBudgetMs = 100.0;
};

struct Scene {
  std::vector<std::shared_ptr<DataSource>> sources;
  std::vector<VObject> objects;  // fixed compositing order at a shared sample: this order
  Camera camera;
  std::vector<Light> lights{Light{}};
  glm::vec4 background{0.0f, 0.0f, 0.0f, 1.0f};  // straight (not premultiplied) RGBA
  RenderSettings render;
};

}  // namespace vobj::render
