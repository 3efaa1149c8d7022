#pragma once
// `vobj bench NAME`: each benchmark lives in bench_<name>.cpp and registers itself here, as the
// sub-commands of `vobj` do in command.h:
//   static vobj::bench::Registrar reg{"overlap", "segmented vs reference", [](CLI::App& sub) {
//     auto o = std::make_shared<Opts>(); sub.add_option(...);
//     return [o] { return run(*o); };   // exit code
//   }};
// Benchmarks report ratios measured in one run and are never asserted in tests
// (docs/performance.md lists the commands and the numbers).
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.h"

#if defined(VOBJ_HAVE_RENDER)
#include "vobj/render/image/image.h"
#include "vobj/render/renderers/renderer.h"
#include "vobj/render/scene/scene.h"
#endif

namespace vobj::bench {

// Every benchmark writes files and JSON.
namespace fs = std::filesystem;
using nlohmann::json;

// The folder of real studies the benchmarks read by default (--data).
inline constexpr const char* kDataDir = "../shared/data";
// --data DIR: that folder.
void addDataOption(CLI::App& c, std::string& data);

struct Registrar {
  Registrar(std::string name, std::string summary, cli::Setup setup);
};
std::vector<cli::CommandSpec>& registry();

double msSince(std::chrono::steady_clock::time_point t);
// CPU time of the whole process (all threads): on a shared machine wall time includes whatever
// else runs, CPU time mostly does not. Benchmarks report both.
double processCpuMs();
double median(std::vector<double> v);

// Wall and CPU (whole process) milliseconds of repeated runs of one case. Compared cases are run
// in turn (a.run(...); b.run(...); in one loop), so drift in the machine's load hits them alike.
struct Timings {
  std::vector<double> wall, cpu;
  void run(const std::function<void()>& f);
  double wallMedian() const { return median(wall); }
  double cpuMedian() const { return median(cpu); }
};
// Writes `j` to `path` (nothing when `path` is empty) and says so.
void writeJson(const std::string& path, const nlohmann::json& j);

// The program `name` in a folder of PATH, or "" when there is none.
std::string findOnPath(const std::string& name);
// Runs args[0] (a path) with args, its standard output and error written to `log`; returns its
// exit status, -1 when it could not be started or did not exit normally.
int runProgram(const std::vector<std::string>& args, const std::filesystem::path& log);

// Options every benchmark has.
struct CommonOpts {
  std::string json;  // "": no JSON file
  int runs = 3;      // runs per case
  int threads = 0;   // 0: the default
};
// --json, --runs (saying what a run gives, e.g. "renders per case (median)") and, unless
// `threads` is false, --threads.
void addCommonOptions(CLI::App& c, CommonOpts& o, const std::string& runs, bool threads = true);

// Options of the benchmarks on the real studies in `data`, or on the synthetic torso phantom
// (when asked, or when the studies are not there).
struct StudyOpts : CommonOpts {
  std::string data = kDataDir;
  bool synthetic = false;
};
// --data and --synthetic.
void addStudyOptions(CLI::App& c, StudyOpts& o);

#if defined(VOBJ_HAVE_RENDER)
// Options of the whole-renderer benchmarks on the benchmark CT (overlap, layout).
struct RenderOpts : StudyOpts {
  int width = 512, height = 512;
  double stepMm = 1.0;
  int tile = 0;  // segmented renderer's screen tile edge (0: the default)
};
void addRenderOptions(CLI::App& c, RenderOpts& o);

double counter(const render::RenderStats& s, const std::string& name);
double phase(const render::RenderStats& s, const std::string& name);

// The CT of the benchmarks: the ACRIN CT, else a generated CT phantom series, else the synthetic
// torso. `what` says which.
std::shared_ptr<render::DataSource> loadCt(const RenderOpts& o, std::string& what);
// Two objects on one CT moved apart along x so that their boxes overlap by `overlap` of the box
// width, seen from the front; one camera for all overlaps (framing the 0% case).
render::Scene overlapScene(const std::shared_ptr<render::DataSource>& ct, double overlap,
                           const RenderOpts& o);

// The CT (HU) and PET (SUV) of the fusion benchmarks (accuracy, interaction): the ACRIN PET/CT in
// `data` (builds with io/), else the synthetic torso phantom on two grids of one extent. `what`
// says which.
struct FusionSources {
  std::shared_ptr<render::DataSource> ct, pet;
  std::string what;
};
FusionSources loadFusionSources(const std::string& data, bool synthetic);

// Differences of two premultiplied float images over all four channels, accumulated in double.
struct FloatDifference {
  double rmse = 0.0;
  double maxAbs = 0.0;
  double psnr = 0.0;  // 20 log10(1 / rmse), peak 1 (premultiplied values are in [0, 1]); inf when equal
};
FloatDifference compareFloat(const render::Image& a, const render::Image& b);
#endif

}  // namespace vobj::bench
