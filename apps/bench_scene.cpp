// What the whole-renderer benchmarks share: the benchmark CT, the two-object overlap scene, the
// renderers' counters and float image differences.
#if defined(VOBJ_HAVE_RENDER)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "bench.h"
#include "vobj/core/error.h"
#include "vobj/render/phantoms/synthetic.h"
#if defined(VOBJ_HAVE_IO) && __has_include("vobj/io/load.h")
#include "vobj/io/load.h"
#define VOBJ_BENCH_WITH_IO 1
#endif

namespace vobj::bench {

using namespace vobj::render;

void addRenderOptions(CLI::App& c, RenderOpts& o) {
  addCommonOptions(c, o, "renders per case (median)");
  addStudyOptions(c, o);
  c.add_option("--width", o.width, "image width");
  c.add_option("--height", o.height, "image height");
  c.add_option("--step", o.stepMm, "sample step in mm");
  c.add_option("--tile", o.tile, "segmented renderer's screen tile edge in pixels (default: the renderer's)");
}

double counter(const RenderStats& s, const std::string& name) {
  for (const auto& [k, v] : s.counters)
    if (k == name) return v;
  return 0.0;
}

double phase(const RenderStats& s, const std::string& name) {
  for (const auto& [k, v] : s.phaseMs)
    if (k == name) return v;
  return 0.0;
}

std::shared_ptr<DataSource> loadCt(const RenderOpts& o, std::string& what) {
#ifdef VOBJ_BENCH_WITH_IO
  if (!o.synthetic) {
    const std::vector<fs::path> candidates = {fs::path(o.data) / "acrin-nsclc-fdg-pet" / "CT",
                                              fs::path("sample_data/out/phantoms")};
    for (const fs::path& p : candidates) {
      if (!fs::exists(p)) continue;
      try {
        std::vector<Volume> v = io::load(p);
        if (v.empty()) continue;
        what = p.string();
        return std::make_shared<DataSource>("ct", std::make_shared<const Volume>(std::move(v.front())));
      } catch (const Error& e) {
        std::fprintf(stderr, "bench: cannot load %s (%s), trying the next CT\n", p.string().c_str(),
                     e.what());
      }
    }
  }
#endif
  what = "synthetic torso CT 256x192x160 at 1.5 mm";
  return synth::makeSource("ct", synth::makeTorsoCt({256, 192, 160}, {1.5, 1.5, 1.5}));
}

FusionSources loadFusionSources(const std::string& data, bool synthetic) {
  FusionSources s;
#ifdef VOBJ_BENCH_WITH_IO
  const fs::path study = fs::path(data) / "acrin-nsclc-fdg-pet";
  if (!synthetic && fs::exists(study / "CT") && fs::exists(study / "PET_AC")) {
    std::vector<Volume> ct = io::load(study / "CT");
    std::vector<Volume> pet = io::load(study / "PET_AC");
    if (ct.empty() || pet.empty()) throw IoError("no series found", {study.string()});
    Volume p = std::move(pet.front());
    if (!p.metadata.suvFactor) throw IoError("the PET has no SUV factor", {(study / "PET_AC").string()});
    // In SUV, as a scene file's "units": "suv" loads it (scene_file.h).
    p.rescaleSlope *= *p.metadata.suvFactor;
    p.rescaleIntercept *= *p.metadata.suvFactor;
    p.metadata.suvFactor = 1.0;
    s.ct = std::make_shared<DataSource>("ct", std::make_shared<const Volume>(std::move(ct.front())));
    s.pet = std::make_shared<DataSource>("pet", std::make_shared<const Volume>(std::move(p)));
    s.what = (study / "CT").string() + " and " + (study / "PET_AC").string() + " (one Frame of Reference)";
    return s;
  }
#endif
  // The torso phantom on two grids of one extent (320 x 240 x 280 mm), so both show one anatomy.
  s.ct = synth::makeSource("ct", synth::makeTorsoCt({128, 96, 112}, {2.5, 2.5, 2.5}));
  s.pet = synth::makeSource("pet", synth::makeTorsoPet({40, 30, 35}, {8.0, 8.0, 8.0}));
  s.what = "synthetic torso phantom: CT 128x96x112 at 2.5 mm (HU), PET 40x30x35 at 8 mm (SUV)";
  if (!synthetic) s.what += " (" + (fs::path(data) / "acrin-nsclc-fdg-pet").string() + " not found)";
  return s;
}

Scene overlapScene(const std::shared_ptr<DataSource>& ct, double overlap, const RenderOpts& o) {
  Scene s;
  s.sources.push_back(ct);
  const Volume& v = ct->volume();
  const dvec3 lo = transformPoint(v.worldFromVoxel(), dvec3(-0.5)),
              hi = transformPoint(v.worldFromVoxel(), dvec3(v.dims()) - 0.5);
  const dvec3 centre = 0.5 * (lo + hi), extent = glm::abs(hi - lo);
  const double shift = (1.0 - overlap) * extent.x;
  for (int i = 0; i < 2; ++i) {
    VObject obj;
    obj.id = i == 0 ? "left" : "right";
    obj.source = ct;
    obj.transfer = synth::ctTransfer();
    if (i == 1) {
      std::vector<TransferPoint> pts = obj.transfer.points();
      for (auto& p : pts) p.rgb = glm::vec3(p.rgb.b, p.rgb.g, p.rgb.r);  // the second one bluish
      obj.transfer = TransferFunction(pts);
    }
    obj.worldFromObject = translation(dvec3((i == 0 ? -0.5 : 0.5) * shift, 0.0, 0.0) - centre);
    s.objects.push_back(obj);
  }
  const double radius = 0.5 * glm::length(dvec3(2.0 * extent.x, extent.y, extent.z));
  s.camera = synth::framingCamera(dvec3(0.0), radius, dvec3(0.0, 1.0, 0.0));
  s.render.width = o.width;
  s.render.height = o.height;
  s.render.stepMm = o.stepMm;
  s.render.threads = o.threads;
  return s;
}

FloatDifference compareFloat(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height) throw ArgumentError("image sizes differ");
  double sum = 0.0, mx = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 4; ++c) {
      const double d = double(a.pixels[i][c]) - double(b.pixels[i][c]);
      sum += d * d;
      mx = std::max(mx, std::abs(d));
    }
  FloatDifference r;
  r.rmse = std::sqrt(sum / std::max<double>(1.0, 4.0 * double(a.pixels.size())));
  r.maxAbs = mx;
  r.psnr = r.rmse > 0.0 ? 20.0 * std::log10(1.0 / r.rmse) : std::numeric_limits<double>::infinity();
  return r;
}

}  // namespace vobj::bench
#endif
