// `vobj bench-io [--files N] [--data DIR]`: header scan rate on N generated DICOM files, and load
// times of the ACRIN CT and PET of ../shared/data. Measured, never asserted (docs/performance.md).
#ifdef VOBJ_HAVE_IO
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "command.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/io/dicom.h"
#include "vobj/io/dicom_writer.h"
#include "vobj/io/load.h"

namespace {

struct Opts {
  int files = 2000;
  std::string data = "../shared/data";
  int repeats = 3;
};

double seconds(std::chrono::steady_clock::time_point a) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

// User + system CPU seconds of every thread of the process so far. On a shared machine the wall
// time depends on what else runs; the CPU time of a run does not, and cpu/wall shows the
// parallelism actually obtained.
double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::string loadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  if (!(in >> a >> b >> c)) return "unknown";
  return a + " " + b + " " + c;
}

int run(const Opts& o) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "vobj_bench_scan";
  fs::remove_all(dir);
  // 64x64 slices, 100 per series, complete CT headers from the DICOM writer: realistic header
  // sizes, small pixel payloads.
  const int perSeries = 100, seriesCount = (o.files + perSeries - 1) / perSeries;
  for (int si = 0; si < seriesCount; ++si) {
    const int slices = std::min(perSeries, o.files - si * perSeries);
    vobj::Volume v({64, 64, slices}, vobj::VoxelType::Int16, vobj::scaling({1.0, 1.0, 2.0}));
    vobj::io::DicomSeriesParams params;
    params.uidSeed = "vobj-bench-scan-" + std::to_string(si);
    params.seriesNumber = si + 1;
    params.seriesDescription = "scan benchmark " + std::to_string(si);
    vobj::io::writeDicomSeries(v, dir / ("s" + std::to_string(si)), params);
  }
  std::printf("threads: %d, load average at start: %s\n", vobj::defaultThreadCount(), loadAverage().c_str());
  double best = 1e30;
  std::size_t series = 0;
  for (int r = 0; r < o.repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    auto scan = vobj::io::scanDicom({dir});
    series = vobj::io::groupDicom(scan).size();
    best = std::min(best, seconds(t0));
  }
  std::printf("scan+group %d files (%zu series): %.3f s best of %d = %.0f files/s\n", o.files, series, best, o.repeats,
              o.files / best);
  fs::remove_all(dir);
  for (const char* sub : {"acrin-nsclc-fdg-pet/CT", "acrin-nsclc-fdg-pet/PET_AC"}) {
    const fs::path p = fs::path(o.data) / sub;
    if (!fs::exists(p)) {
      std::printf("%s: absent, skipped\n", p.c_str());
      continue;
    }
    double b = 1e30, bCpu = 0.0, bScan = 1e30;
    glm::ivec3 dims{0};
    for (int r = 0; r < o.repeats; ++r) {
      // Headers only (scan + grouping), the part of a load that precedes any decode.
      const auto s0 = std::chrono::steady_clock::now();
      auto scan = vobj::io::scanDicom({p});
      vobj::io::groupDicom(scan);
      bScan = std::min(bScan, seconds(s0));
      const double c0 = cpuSeconds();
      const auto t0 = std::chrono::steady_clock::now();
      const auto v = vobj::io::load(p);
      const double wall = seconds(t0);
      if (wall < b) {
        b = wall;
        bCpu = cpuSeconds() - c0;
      }
      dims = v.front().dims();
    }
    std::printf("load %s (%dx%dx%d): %.3f s best of %d (cpu %.3f s, cpu/wall %.2f; of which header scan %.3f s)\n", sub,
                dims.x, dims.y, dims.z, b, o.repeats, bCpu, bCpu / b, bScan);
  }
  return 0;
}

vobj::cli::Registrar reg{"bench-io", "Benchmark DICOM header scanning and ACRIN CT/PET loading", [](CLI::App& sub) {
                           auto opts = std::make_shared<Opts>();
                           sub.add_option("--files", opts->files, "Generated files to scan (default 2000)");
                           sub.add_option("--data", opts->data, "Folder of real studies (default ../shared/data)");
                           sub.add_option("--repeats", opts->repeats, "Best of this many runs (default 3)");
                           return [opts] { return run(*opts); };  // typed errors: main(), exit 2
                         }};

}  // namespace
#endif
