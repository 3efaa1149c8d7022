#pragma once
// Slices through the scene in patient space (Qt-free, so tests check them against known volumes).
// Axial, coronal and sagittal planes are the patient's (LPS world) planes through a point, shown
// in the radiological convention: axial seen from the feet (patient's right on the screen's left,
// anterior up), coronal seen from the front (patient's right on the left, superior up), sagittal
// seen from the patient's left (anterior on the left, superior up).
#include <string>
#include <vector>

#include "vobj/render/scene/scene.h"

namespace vobj::gui {

enum class SliceAxis { Axial, Coronal, Sagittal };

// Pixel (i, j) of a slice image (i to the right, j down) shows world point
// origin + (i + 0.5) * right + (j + 0.5) * down.
struct SliceGeometry {
  dvec3 origin{0.0};
  dvec3 right{1.0, 0.0, 0.0};
  dvec3 down{0.0, 1.0, 0.0};
  int width = 0, height = 0;
  dvec3 worldAt(double i, double j) const { return origin + (i + 0.5) * right + (j + 0.5) * down; }
  // The pixel position (i, j, fractional) of a world point projected onto the plane.
  glm::dvec2 pixelOf(const dvec3& world) const;
};

// A width x height view of the plane through `point` normal to `axis`, covering the box
// [lo, hi] (the scene's visible bounds) with square pixels, centred on the box.
SliceGeometry sliceGeometry(SliceAxis axis, const dvec3& point, const dvec3& lo, const dvec3& hi, int width,
                            int height);

// The object's physical value (Volume::value, trilinear between voxel centres) at a world point,
// through worldFromObject; NaN outside its voxel grid.
double sampleValue(const render::VObject& object, const dvec3& world);
// sampleValue at every pixel of the slice, row by row.
std::vector<float> sampleSlice(const render::VObject& object, const SliceGeometry& geometry);

// Window / level (width / centre) of a greyscale display: grey = (v - (level - window / 2)) / window
// clamped to [0, 1].
struct WindowLevel {
  double window = 400.0;
  double level = 40.0;
  double grey(double value) const;
};
struct WindowPreset {
  std::string name;
  WindowLevel wl;
};
// CT presets in HU: soft tissue, lung, bone, brain, liver.
const std::vector<WindowPreset>& ctWindowPresets();

// A value and its unit as a reader wants it: HU for CT, SUV for PET with an SUV factor (and the
// stored unit beside it), the loader's unit otherwise.
std::string describeValue(const Volume& volume, double value);

}  // namespace vobj::gui
