// `vobj bench bound`: the packet kernel's per-sample work alone (render/kernels/kernel_bound.h), on one
// core: cache resident with 100 / 75 / 50 / 25 % of the lanes working, and streaming a CT-sized
// volume's records brick by brick with and without the kernel's prefetch.
#if defined(VOBJ_HAVE_RENDER)
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench.h"
#include "vobj/core/error.h"
#include "vobj/render/kernels/kernel_bound.h"
#include "vobj/render/renderers/segmented_renderer.h"

namespace vobj::bench {
namespace {

using namespace vobj::render;

struct Opts : CommonOpts {
  std::uint64_t boundSteps = 4000000;
  std::vector<int> boundBricks{16, 16, 4};
};

int runBound(const Opts& o) {
  struct Row {
    std::string name;
    KernelBoundCase c;
  };
  const int lanes = SegmentedRenderer::packetLanesAvailable();
  std::vector<Row> rows;
  for (const int m : {lanes, lanes * 3 / 4, lanes / 2, lanes / 4}) {
    Row r;
    r.name = "resident, " + std::to_string(m) + " working";
    r.c.workLanes = m;
    r.c.steps = o.boundSteps;
    r.c.runs = o.runs;
    rows.push_back(r);
  }
  for (const bool pf : {true, false}) {
    Row r;
    r.c.streaming = true;
    r.c.prefetch = pf;
    r.c.bricksX = o.boundBricks[0];  // three values: CLI11 expected(3)
    r.c.bricksY = o.boundBricks[1];
    r.c.bricksZ = o.boundBricks[2];
    r.c.runs = o.runs;
    r.name = std::string("streaming, ") + (pf ? "prefetch" : "no prefetch");
    rows.push_back(r);
  }
  for (const Row& r : rows) checkKernelBoundCase(r.c);  // every case before the first one runs
  if (lanes == 0) {
    std::printf("kernel bound: no packet kernel on this CPU (or VOBJ_SIMD=0): nothing to measure\n");
    writeJson(o.json, json{{"benchmark", "bound"}, {"kernel", "scalar"}, {"cases", json::array()}});
    return 0;
  }
  json out = {{"benchmark", "bound"},
              {"kernel", SegmentedRenderer::packetKernelName()},
              {"lanes", lanes},
              {"runs", o.runs},
              {"cases", json::array()}};
  std::printf(
      "kernel bound: %s (%d lanes), one core, best of %d; default material, one headlight, every sample "
      "shaded\n",
      SegmentedRenderer::packetKernelName().c_str(), lanes, std::max(1, o.runs));
  std::printf("%-26s %10s %12s %14s %10s\n", "case", "records MiB", "calls", "M shaded/s", "ns/call");
  for (const Row& r : rows) {
    const KernelBoundResult k = measureKernelBound(r.c);
    VOBJ_CHECK(
        k.finite && k.recordSamples == k.shadedSamples,
        "kernel bound: case " + r.name + " composited a non-finite colour or left the gradient records");
    std::printf("%-26s %10.1f %12llu %14.1f %10.1f\n", r.name.c_str(), k.recordMiB,
                static_cast<unsigned long long>(k.steps), k.shadedPerSecond() / 1e6, k.nsPerCall());
    out["cases"].push_back({{"case", r.name},
                            {"streaming", r.c.streaming},
                            {"prefetch", r.c.prefetch},
                            {"working_lanes", r.c.workLanes},
                            {"record_mib", k.recordMiB},
                            {"calls", k.steps},
                            {"shaded_samples", k.shadedSamples},
                            {"seconds", k.seconds},
                            {"mshaded_per_s", k.shadedPerSecond() / 1e6},
                            {"ns_per_call", k.nsPerCall()}});
  }
  writeJson(o.json, out);
  return 0;
}

const Registrar reg{
    "bound", "the packet kernel's per-sample work alone, no traversal (the ceiling of any traversal)",
    [](CLI::App& sub) {
      auto o = std::make_shared<Opts>();
      addCommonOptions(sub, *o, "runs per case (best)", false);  // one core
      sub.add_option("--steps", o->boundSteps, "kernel calls of each cache-resident case (4000000)");
      sub.add_option("--bricks", o->boundBricks,
                     "streaming volume in bricks of 32^3: x y z (16 16 4: 256 MiB)")
          ->expected(3);
      return [o] { return runBound(*o); };
    }};

}  // namespace
}  // namespace vobj::bench
#endif
