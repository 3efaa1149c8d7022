// Session 5: what a new renderer per frame cost the viewer. Renders a 512x512x135 torso phantom
// (0.98 x 0.98 x 3 mm, labels, 256x256, 2 threads) with one persistent SegmentedRenderer and a
// fresh one in turn, and prints the "prepare" phase (where the visibility is computed when the
// renderer's cache does not hold it). Not built by CMake; from the repository root, after
// `cmake --build build/lead`:
//   g++ -std=c++20 -O2 -fopenmp -I render/include -I core/include -I build/lead/core/include \
//     docs/experiments/visibility-per-frame.cpp build/lead/render/libvobj_render.a \
//     build/lead/core/libvobj_core.a -o /tmp/visibility-per-frame && OMP_WAIT_POLICY=passive /tmp/visibility-per-frame
#include <chrono>
#include <cstdio>
#include "vobj/render/segmented_renderer.h"
#include "vobj/render/synthetic.h"
using namespace vobj; using namespace vobj::render;
int main() {
  Scene s = synth::torsoScene({512, 512, 135}, {0.98, 0.98, 3.0}, 256, 256);
  s.render.threads = 2;
  SegmentedRenderer persistent;
  RenderStats st;
  persistent.render(s, &st);  // builds bricks, octree, records
  for (int i = 0; i < 3; ++i) {
    persistent.render(s, &st);
    double prep = 0; for (auto& [k, v] : st.phaseMs) if (k == "prepare") prep = v;
    std::printf("persistent: total %.1f ms prepare %.1f ms\n", st.totalMs, prep);
    SegmentedRenderer fresh;
    fresh.render(s, &st);
    for (auto& [k, v] : st.phaseMs) if (k == "prepare") prep = v;
    std::printf("fresh:      total %.1f ms prepare %.1f ms\n", st.totalMs, prep);
  }
}
