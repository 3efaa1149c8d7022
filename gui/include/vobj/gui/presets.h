#pragma once
// The transfer-function presets and value histograms live in render/ (vobj/render/scene/presets.h), where
// the scene builders use them too; the viewer names them in its own namespace.
#include "vobj/render/scene/presets.h"

namespace vobj::gui {

using render::computeHistogram;
using render::defaultTransfer;
using render::Histogram;
using render::histogramOf;
using render::makePreset;
using render::Preset;
using render::presets;
using render::presetsFor;

}  // namespace vobj::gui
