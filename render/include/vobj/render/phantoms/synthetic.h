#pragma once
// Procedural volumes and scenes: the one place tests, benchmarks, demos and scene-file `phantom`
// sources get synthetic data from. Everything here is deterministic (same arguments, same bits,
// any thread count) and available in every voxel type.
//
// Geometry convention: unless a function says otherwise, a volume of dims n and spacing s is
// centred on the world origin, axis aligned: worldFromVoxel = T(-(n-1)/2 * s) * S(s), so voxel
// centre (i, j, k) sits at ((i - (n.x-1)/2) s.x, ...). World is LPS millimetres: x to the patient's
// left, y posterior, z superior; the default cameras look from the front (-y) with +z up.
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/core/volume.h"
#include "vobj/render/phantoms/torso_phantom.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render::synth {

// ---------------------------------------------------------------------------------------------
// Grids and filling.

dmat4 centeredWorldFromVoxel(glm::ivec3 dims, dvec3 spacing);

// A volume whose voxel (i, j, k) holds f(world position of its centre), clamped and rounded to
// `type` (Volume::setStoredValue). Slope 1, intercept 0.
Volume makeVolume(glm::ivec3 dims, dvec3 spacing, VoxelType type,
                  const std::function<double(const dvec3&)>& f);
// Same, with an explicit worldFromVoxel (f still receives world positions).
Volume makeVolume(glm::ivec3 dims, const dmat4& worldFromVoxel, VoxelType type,
                  const std::function<double(const dvec3&)>& f);

// Deterministic hash noise in [-1, 1] for integer coordinates and a seed.
double hashNoise(int i, int j, int k, std::uint32_t seed);

// ---------------------------------------------------------------------------------------------
// Simple analytic volumes.

// Every voxel = value.
Volume makeSlab(glm::ivec3 dims, dvec3 spacing, double value, VoxelType type = VoxelType::Float32);

// Stored value = c.x * i + c.y * j + c.z * k + c.w in voxel indices (exactly linear: trilinear
// reconstruction and central differences reproduce it). Pick c so values fit `type`.
Volume makeLinearRamp(glm::ivec3 dims, dvec3 spacing, glm::dvec4 c, VoxelType type = VoxelType::Float32);

// A ball of radius radiusMm at the grid centre: `inside` at the centre, `outside` far away, with a
// smooth (smoothstep) radial falloff of total width 2 * falloffMm around the radius.
Volume makeBall(glm::ivec3 dims, dvec3 spacing, double radiusMm, double inside = 200.0, double outside = 0.0,
                double falloffMm = 2.0, VoxelType type = VoxelType::Float32);

// Sum of a few anisotropic Gaussians of peak `peak` at fixed, off-centre positions (relative to
// the extent): smooth, non-symmetric, with gradients in every direction. Values in [0, ~peak].
Volume makeGradientBlob(glm::ivec3 dims, dvec3 spacing, double peak = 200.0,
                        VoxelType type = VoxelType::Float32);

// ---------------------------------------------------------------------------------------------
// Medical-looking phantoms. Shapes are defined relative to the volume's extent, so any grid works.

// The torso volumes sample the torso phantom (torso_phantom.h, also the anatomy of the DICOM
// studies vobj-phantoms writes, with the same labels), scaled per axis so that the phantom's box
// [kTorsoLo, kTorsoHi] fills the grid: any grid shows the whole torso.
const char* torsoLabelName(int label);
// Where a world point of a centred grid of `dims` and `spacing` samples the phantom (mm).
dvec3 torsoPhantomPoint(const dvec3& world, glm::ivec3 dims, dvec3 spacing);

// CT-like torso in HU (int16 by default): the phantom's contrast-enhanced CT values (air -1000,
// fat -100, lungs -850, liver 105, kidneys 120-170, blood pool 250-360, aorta 320, bone 260-850)
// with +-10 HU noise (seed) inside the body. Other types store the same values clamped (uint
// types lose negative HU: use int16 or float).
Volume makeTorsoCt(glm::ivec3 dims = {96, 64, 80}, dvec3 spacing = {4.0, 4.0, 4.0},
                   VoxelType type = VoxelType::Int16, std::uint32_t seed = 1);
// The matching label volume (uint8 by default; TorsoLabel values) on the same grid.
Volume makeTorsoLabels(glm::ivec3 dims = {96, 64, 80}, dvec3 spacing = {4.0, 4.0, 4.0},
                       VoxelType type = VoxelType::UInt8);
// PET-like uptake (float SUV) of the same anatomy, usually on a coarser grid: the phantom's FDG
// SUV (myocardium 7, kidneys 6, liver 2.2, bladder 30), its liver metastasis at `lesionSuv` and
// its two lung nodules scaled alike (12/8 and 9/8 of it).
Volume makeTorsoPet(glm::ivec3 dims = {48, 32, 40}, dvec3 spacing = {8.0, 8.0, 8.0},
                    VoxelType type = VoxelType::Float32, double lesionSuv = 8.0);
// One phase of a beating left ventricle (HU, int16 by default): myocardium shell 100 HU around a
// contrast blood pool 300 HU in soft tissue 40 HU; the cavity radius follows
// r(phase) = r0 * (1 - 0.25 * (1 - cos(2 pi phase / phaseCount)) / 2).
Volume makeCardiacPhase(int phase, int phaseCount, glm::ivec3 dims = {64, 64, 64},
                        dvec3 spacing = {1.5, 1.5, 1.5}, VoxelType type = VoxelType::Int16);
// The value (HU) of that phase at a world point of the same grid, before rounding to the voxel
// type: what makeCardiacPhase() stores at every voxel centre (it evaluates it only near the two
// surfaces and fills the constant spans between them).
double cardiacPhaseValue(const dvec3& world, int phase, int phaseCount, glm::ivec3 dims = {64, 64, 64},
                         dvec3 spacing = {1.5, 1.5, 1.5});

// ---------------------------------------------------------------------------------------------
// Named generators, for scene-file `phantom` sources:
//   {"generator": "ball", "dims": [64,64,64], "spacing": [1,1,1], "type": "float32",
//    "params": {"radius_mm": 20}}
// Generators and their parameters (defaults in brackets; dims/spacing default to the function's):
//   slab          value [100]
//   ramp          cx [1] cy [0] cz [0] cw [0]
//   ball          radius_mm [0.35 * smallest extent] inside [200] outside [0] falloff_mm [2]
//   blob          peak [200]
//   torso_ct      seed [1]
//   torso_labels  -
//   torso_pet     lesion_suv [8]
//   cardiac       phase [0] phase_count [10]
struct PhantomSpec {
  std::string generator;
  std::optional<glm::ivec3> dims;
  std::optional<dvec3> spacing;
  std::optional<VoxelType> type;
  std::map<std::string, double> params;
};
// Throws ArgumentError naming the generator or parameter for unknown names or bad values.
Volume makePhantom(const PhantomSpec& spec);
std::vector<std::string> phantomGenerators();
// Parameter names a generator accepts (empty for an unknown generator).
std::vector<std::string> phantomParameters(const std::string& generator);

// ---------------------------------------------------------------------------------------------
// Transfer functions and cameras.

// Alpha 0 below lo, rising linearly to alphaMax at hi and above; constant colour.
TransferFunction rampTransfer(float lo, float hi, glm::vec3 rgb, float alphaMax);
// Constant colour and alpha for every value.
TransferFunction constantTransfer(glm::vec3 rgb, float alpha);
// A CT preset in HU: soft tissue faint red, bone ivory.
TransferFunction ctTransfer();

// Camera at distance `distanceMm` from `target` looking along `viewDir` (default +y, i.e. from the
// patient's front), +z up. Perspective with fov 30 degrees or orthographic with view height
// heightMm.
Camera perspectiveCamera(dvec3 target, double distanceMm, dvec3 viewDir = {0, 1, 0},
                         double fovDegrees = 30.0);
Camera orthographicCamera(dvec3 target, double heightMm, dvec3 viewDir = {0, 1, 0},
                          double distanceMm = 1000.0);
// A perspective camera that frames a sphere of radius radiusMm around target (fov 30 degrees).
Camera framingCamera(dvec3 target, double radiusMm, dvec3 viewDir = {0, 1, 0});

// ---------------------------------------------------------------------------------------------
// Scenes. Every builder returns a complete scene (sources, objects, camera, one headlight, black
// opaque background, settings of `width` x `height`, step 1 mm, opacity unit 1 mm).

std::shared_ptr<DataSource> makeSource(std::string id, Volume volume,
                                       std::optional<Volume> labels = std::nullopt);

// One ball of `size`^3 voxels (1 mm) in `type`, ramp transfer function, framed by the camera.
Scene singleObjectScene(VoxelType type = VoxelType::Float32, int size = 64, int width = 128,
                        int height = 128);
// Two balls of `size`^3 voxels side by side along x whose boxes overlap by overlapFraction of the
// box width (0: touching, 1: coincident); each its own source, one red, one blue.
Scene overlappingPair(double overlapFraction, VoxelType type = VoxelType::Float32, int size = 64,
                      int width = 128, int height = 128);
// n objects on a few shared sources (ball, blob, ramp-ish) placed on a jittered grid with
// deterministic rotations, neighbours overlapping; every object its own colour.
Scene manyObjects(int n, VoxelType type = VoxelType::Float32, int size = 48, int width = 128,
                  int height = 128);
// The torso phantom with labels and per-region transfer functions and materials.
Scene torsoScene(glm::ivec3 dims = {96, 64, 80}, dvec3 spacing = {4.0, 4.0, 4.0}, int width = 128,
                 int height = 128);

}  // namespace vobj::render::synth
