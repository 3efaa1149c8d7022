// `vobj bench registration`: time against target registration error on the ACRIN PET/CT pair for
// pyramid and sampling settings, and elastix on the same pair in the same run when it is
// installed. The PET's geometry is moved by known rigid motions (new Frame of Reference), so the
// truth is exact; TRE is measured over the PET's body. Measured, never asserted
// (docs/registration.md, "Accuracy and speed").
#if defined(VOBJ_HAVE_IO) && defined(VOBJ_HAVE_REGISTRATION)
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bench.h"
#include "vobj/core/error.h"
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"
#include "vobj/registration/evaluation.h"
#include "vobj/registration/register.h"


namespace vobj::bench {
namespace {

using namespace vobj::registration;

struct Opts {
  std::string data = kDataDir;
  std::string elastixParams = "../shared/tools/elastix-rigid.txt";
  std::string json;
  int threads = 2;
  int motions = 2;
  bool noElastix = false;
  std::string only;  // run only the cases whose name contains this ("elastix": elastix alone)
  std::vector<std::string> settings;  // --set KEY=VALUE, applied to every case run
};

struct Case {
  std::string name;
  std::function<void(RegistrationParams&)> set;
};

std::vector<Level> parseLevels(const std::string& text) {
  // "8:4,4:2,2:0": shrink:sigmaMm per level, coarse to fine.
  std::vector<Level> levels;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    Level l;
    if (std::sscanf(item.c_str(), "%d:%lf", &l.shrink, &l.sigmaMm) != 2)
      throw ArgumentError("--set levels=" + text + ": give shrink:sigmaMm per level, for example 8:4,4:2,2:0");
    levels.push_back(l);
  }
  return levels;
}

// `--set KEY=VALUE`: a parameter changed in every case run, for exploring settings.
void applySetting(RegistrationParams& p, const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos) throw ArgumentError("--set " + kv + ": give KEY=VALUE");
  const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
  const auto number = [&] {
    try {
      return std::stod(v);
    } catch (const std::exception&) {
      throw ArgumentError("--set " + kv + ": not a number");
    }
  };
  if (k == "levels") p.levels = parseLevels(v);
  else if (k == "samples") p.samples = int(number());
  else if (k == "iterations") p.maxIterations = int(number());
  else if (k == "bins") p.histogramBins = int(number());
  else if (k == "clamp") p.histogramClamp = number();
  else if (k == "rounds") p.finestRounds = int(number());
  else if (k == "A") p.gainA = number();
  else if (k == "alpha") p.gainAlpha = number();
  else if (k == "averaged") p.averagedFraction = number();
  else if (k == "step") p.maxStepMm = number();
  else if (k == "optimiser") p.optimiser = v == "regular-step" ? Optimiser::RegularStep : Optimiser::Stochastic;
  else if (k == "sampling") p.sampling = v == "regular" ? Sampling::Regular : Sampling::Random;
  else if (k == "mask") p.fixedMask.enabled = number() != 0.0;
  else if (k == "seed") p.seed = unsigned(number());
  else
    throw ArgumentError("--set " + kv +
                        ": keys are levels, samples, iterations, bins, clamp, rounds, A, alpha, averaged, step, optimiser, "
                        "sampling, mask, seed");
}

// The settings compared: optimiser, pyramid and finest level, samples, histogram range.
std::vector<Case> cases() {
  const std::vector<Level> l842 = {{8, 4.0}, {4, 2.0}, {2, 0.0}}, l841 = {{8, 4.0}, {4, 2.0}, {1, 0.0}};
  const auto regularStep = [l842](int samples) {
    return [=](RegistrationParams& p) {
      p.optimiser = Optimiser::RegularStep;
      p.levels = l842;
      p.samples = samples;
      p.finestRounds = 3;
      p.histogramClamp = 0.001;
    };
  };
  const auto stochastic = [](std::vector<Level> levels, int samples, int iterations, double clamp = 0.0) {
    return [=](RegistrationParams& p) {
      p.levels = levels;
      p.samples = samples;
      p.maxIterations = iterations;
      p.histogramClamp = clamp;
    };
  };
  return {
      {"regular step 8/4/2, 5000 fixed, 3 rounds, clamp 0.1 %", regularStep(5000)},
      {"regular step 8/4/2, 20000 fixed, 3 rounds, clamp 0.1 %", regularStep(20000)},
      {"stochastic 8/4/1, 2000 new, 200 it", stochastic(l841, 2000, 200)},
      {"stochastic 8/4/1, 2000 new, 100 it", stochastic(l841, 2000, 100)},
      {"stochastic 8/4/1, 5000 new, 200 it", stochastic(l841, 5000, 200)},
      {"stochastic 8/4/1, 2000 new, 200 it, clamp 0.1 %", stochastic(l841, 2000, 200, 0.001)},
      {"stochastic 8/4/2, 2000 new, 200 it", stochastic(l842, 2000, 200)},
      {"stochastic 4/2/1, 2000 new, 200 it", stochastic({{4, 2.0}, {2, 1.0}, {1, 0.0}}, 2000, 200)},
  };
}

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// CPU seconds of the finished child processes (elastix), which processCpuMs() does not count.
double childrenCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Known motions up to 10 degrees and 20 mm about the PET's centre, the same on every run.
std::vector<dmat4> motions(const Volume& pet, int count) {
  const dvec3 c = pet.worldPosition(0.5 * dvec3(pet.dims() - glm::ivec3(1)));
  const std::vector<dmat4> all = {
      rigidMotion({-0.4, 1.0, 0.3}, 7.0, c, {-15.0, 8.0, 10.0}),
      rigidMotion({1.0, 0.2, -0.5}, -10.0, c, {12.0, -12.0, -10.0}),
      rigidMotion({0.1, -0.3, 1.0}, 5.0, c, {6.0, 18.0, 4.0}),
      rigidMotion({0.7, 0.7, 0.1}, -8.0, c, {-10.0, -5.0, 16.0}),
  };
  return {all.begin(), all.begin() + std::min<std::ptrdiff_t>(count, std::ptrdiff_t(all.size()))};
}

// elastix's result: an Euler transform (angles about x, y, z, then translation; ITK's
// Euler3DTransform with R = Rz Rx Ry) about CenterOfRotationPoint, mapping fixed to moving points.
dmat4 readElastixEuler(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw IoError("elastix wrote no transform", {file.string()});
  std::vector<double> params, center;
  std::string line, transform, initial, zyx = "false";
  const auto values = [](const std::string& l) {
    std::vector<double> v;
    std::stringstream s(l.substr(l.find(' ') + 1));
    double x;
    while (s >> x) v.push_back(x);
    return v;
  };
  const auto word = [](const std::string& l) {
    const auto a = l.find('"'), b = l.rfind('"');
    return a == std::string::npos || b <= a ? std::string() : l.substr(a + 1, b - a - 1);
  };
  while (std::getline(in, line)) {
    if (line.rfind("(TransformParameters ", 0) == 0) params = values(line);
    if (line.rfind("(CenterOfRotationPoint ", 0) == 0) center = values(line);
    if (line.rfind("(Transform ", 0) == 0) transform = word(line);
    if (line.rfind("(InitialTransformParametersFileName ", 0) == 0) initial = word(line);
    if (line.rfind("(ComputeZYX ", 0) == 0) zyx = word(line);
  }
  if (transform != "EulerTransform" || params.size() != 6 || center.size() != 3 || zyx != "false" ||
      (!initial.empty() && initial != "NoInitialTransform"))
    throw IoError("not a single Euler transform as elastix-rigid.txt gives", {file.string()});
  const double cx = std::cos(params[0]), sx = std::sin(params[0]), cy = std::cos(params[1]), sy = std::sin(params[1]),
               cz = std::cos(params[2]), sz = std::sin(params[2]);
  // Column-major (GLM): rows written out in the comments.
  const glm::dmat3 rx(1, 0, 0, 0, cx, sx, 0, -sx, cx);   // [1 0 0; 0 cx -sx; 0 sx cx]
  const glm::dmat3 ry(cy, 0, -sy, 0, 1, 0, sy, 0, cy);   // [cy 0 sy; 0 1 0; -sy 0 cy]
  const glm::dmat3 rz(cz, sz, 0, -sz, cz, 0, 0, 0, 1);   // [cz -sz 0; sz cz 0; 0 0 1]
  const glm::dmat3 r = rz * rx * ry;
  const dvec3 c(center[0], center[1], center[2]), t(params[3], params[4], params[5]);
  dmat4 movingFromFixed(r);
  movingFromFixed[3] = glm::dvec4(c + t - r * c, 1.0);
  return glm::inverse(movingFromFixed);
}

struct Row {
  std::string name;
  double wall = 0, cpu = 0, treRms = 0, treMax = 0;
  int iterations = 0;
  int failures = 0;
};

void print(const Row& r, int motionCount) {
  std::printf("%-52s %8.2f s %8.2f s %9.3f mm %9.3f mm %7d", r.name.c_str(), r.wall / motionCount,
              r.cpu / motionCount, r.treRms / motionCount, r.treMax, r.iterations / motionCount);
  if (r.failures) std::printf("  (%d failed)", r.failures);
  std::printf("\n");
  std::fflush(stdout);
}

int run(const Opts& o) {
  const fs::path dir = fs::path(o.data) / "acrin-nsclc-fdg-pet";
  if (!fs::exists(dir / "CT") || !fs::exists(dir / "PET_AC")) {
    std::printf("bench registration: %s absent, nothing to measure\n", dir.c_str());
    return 0;
  }
  const Volume ct = io::loadOne(dir / "CT");
  const Volume pet = io::loadOne(dir / "PET_AC");
  const std::vector<dmat4> truthMotions = motions(pet, o.motions);
  const int nm = int(truthMotions.size());
  const double petBody = bodyThreshold(pet);
  std::printf("registration benchmark: ACRIN PET_AC (%dx%dx%d) onto CT (%dx%dx%d), Mattes MI, rigid, "
              "%d known motions (up to 10 deg, 20 mm), %d threads; means per motion, max over all\n",
              pet.dims().x, pet.dims().y, pet.dims().z, ct.dims().x, ct.dims().y, ct.dims().z, nm, o.threads);
  std::printf("%-52s %10s %10s %12s %12s %7s\n", "case", "wall", "cpu", "TRE rms", "TRE max", "iters");
  json out{{"benchmark", "registration"}, {"threads", o.threads}, {"motions", nm}, {"cases", json::array()}};
  const auto record = [&](const Row& r) {
    print(r, nm);
    out["cases"].push_back({{"name", r.name},
                            {"wall_s", r.wall / nm},
                            {"cpu_s", r.cpu / nm},
                            {"tre_rms_mm", r.treRms / nm},
                            {"tre_max_mm", r.treMax},
                            {"iterations", r.iterations / nm},
                            {"failures", r.failures}});
  };
  std::vector<Volume> moved;
  for (const dmat4& m : truthMotions) moved.push_back(withMovedGeometry(pet, m));

  for (const Case& c : cases()) {
    if (!o.only.empty() && c.name.find(o.only) == std::string::npos) continue;
    std::string name = c.name;
    for (const auto& kv : o.settings) name += ", " + kv;
    Row row{name};
    for (int i = 0; i < nm; ++i) {
      RegistrationParams p;
      c.set(p);
      for (const auto& kv : o.settings) applySetting(p, kv);
      p.threads = o.threads;
      const double c0 = processCpuMs(), t0 = now();
      try {
        const RegistrationResult r = registerVolumes(ct, moved[std::size_t(i)], p);
        row.wall += now() - t0;
        row.cpu += (processCpuMs() - c0) / 1e3;
        const Tre tre = targetRegistrationError(moved[std::size_t(i)], petBody, r.fixedFromMoving,
                                                glm::inverse(truthMotions[std::size_t(i)]));
        row.treRms += tre.rms;
        row.treMax = std::max(row.treMax, tre.max);
        for (const auto& l : r.levels) row.iterations += l.iterations;
      } catch (const RegistrationError& e) {
        std::printf("  %s, motion %d: %s\n", c.name.c_str(), i, e.what());
        ++row.failures;
      }
    }
    record(row);
  }

  const bool elastixWanted = !o.noElastix && (o.only.empty() || o.only == "elastix");
  const std::string elastix = elastixWanted ? findOnPath("elastix") : "";
  if (elastix.empty()) {
    std::printf("elastix: %s, skipped (Debian package elastix)\n", elastixWanted ? "not installed" : "not asked");
  } else if (!fs::exists(o.elastixParams)) {
    std::printf("elastix: parameter file %s absent, skipped\n", o.elastixParams.c_str());
  } else {
    const fs::path tmp = fs::temp_directory_path() / ("vobj_bench_elastix_" + std::to_string(getpid()));
    fs::create_directories(tmp);
    io::writeNifti(ct, tmp / "ct.nii");
    Row row{"elastix " + fs::path(o.elastixParams).filename().string()};
    for (int i = 0; i < nm; ++i) {
      const fs::path movingFile = tmp / ("pet" + std::to_string(i) + ".nii"), outDir = tmp / ("out" + std::to_string(i));
      io::writeNifti(moved[std::size_t(i)], movingFile);
      fs::create_directories(outDir);
      const double c0 = childrenCpuSeconds(), t0 = now();
      const int rc = runProgram({elastix, "-f", (tmp / "ct.nii").string(), "-m", movingFile.string(), "-p",
                                 o.elastixParams, "-out", outDir.string(), "-threads", std::to_string(o.threads)},
                                outDir / "stdout.txt");
      const double wall = now() - t0, cpu = childrenCpuSeconds() - c0;
      if (rc != 0) {
        std::printf("  elastix, motion %d: exit %d (log %s)\n", i, rc, (outDir / "stdout.txt").c_str());
        ++row.failures;
        continue;
      }
      row.wall += wall;
      row.cpu += cpu;
      const dmat4 estimate = readElastixEuler(outDir / "TransformParameters.0.txt");
      const Tre tre = targetRegistrationError(moved[std::size_t(i)], petBody, estimate,
                                              glm::inverse(truthMotions[std::size_t(i)]));
      row.treRms += tre.rms;
      row.treMax = std::max(row.treMax, tre.max);
    }
    record(row);
    std::printf("elastix wall time includes reading its two NIfTI files (written before the clock starts)\n");
    if (row.failures == 0) fs::remove_all(tmp);
  }
  writeJson(o.json, out);
  return 0;
}

const Registrar reg{"registration", "time vs TRE on the ACRIN PET/CT pair (and elastix when installed)", [](CLI::App& sub) {
                      auto o = std::make_shared<Opts>();
                      addDataOption(sub, o->data);
                      sub.add_option("--elastix-params", o->elastixParams,
                                     "elastix parameter file (../shared/tools/elastix-rigid.txt)");
                      sub.add_flag("--no-elastix", o->noElastix, "do not run elastix even when installed");
                      sub.add_option("--case", o->only,
                                     "run only the cases whose name contains this ('elastix': elastix alone)");
                      sub.add_option("--motions", o->motions, "known rigid motions per case, 1 to 4 (default 2)")
                          ->check(CLI::Range(1, 4));
                      sub.add_option("--threads", o->threads, "threads for ITK and elastix (default 2)")
                          ->check(CLI::Range(1, 256));
                      sub.add_option("--set", o->settings,
                                     "KEY=VALUE changed in every case run (levels=8:4,4:2,2:0 samples iterations "
                                     "bins clamp rounds A alpha averaged step optimiser=stochastic|regular-step "
                                     "sampling=random|regular mask=0|1)");
                      sub.add_option("--json", o->json, "write results as JSON");
                      return [o] { return run(*o); };
                    }};

}  // namespace
}  // namespace vobj::bench
#endif
