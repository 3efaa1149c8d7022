// `vobj bench NAME ...`: one sub-command per benchmark (bench_<name>.cpp, registered through
// bench.h), plus the helpers they share for timing and JSON output.
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <map>

#include "bench.h"
#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"

namespace vobj::bench {

std::vector<cli::CommandSpec>& registry() {
  static std::vector<cli::CommandSpec> r;
  return r;
}

Registrar::Registrar(std::string name, std::string summary, cli::Setup setup) {
  registry().push_back({std::move(name), std::move(summary), std::move(setup)});
}

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

double processCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

void Timings::run(const std::function<void()>& f) {
  const auto t = std::chrono::steady_clock::now();
  const double c = processCpuMs();
  f();
  wall.push_back(msSince(t));
  cpu.push_back(processCpuMs() - c);
}

void addCommonOptions(CLI::App& c, CommonOpts& o, const std::string& runs, bool threads) {
  c.add_option("--json", o.json, "write results as JSON");
  c.add_option("--runs", o.runs, runs);
  if (threads) c.add_option("--threads", o.threads, "threads (0: default)");
}

void writeJson(const std::string& path, const nlohmann::json& j) {
  if (path.empty()) return;
  writeFileAtomically(path, j.dump(2) + "\n");
  std::printf("wrote %s\n", path.c_str());
}

namespace {

const cli::Registrar reg{
    "bench", "Benchmarks measured as ratios in one run (`vobj bench --help` lists them)", [](CLI::App& sub) {
      sub.require_subcommand(1);
      auto& specs = registry();
      std::sort(specs.begin(), specs.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
      auto actions = std::make_shared<std::map<CLI::App*, cli::Action>>();
      for (const auto& spec : specs) {
        CLI::App* b = sub.add_subcommand(spec.name, spec.summary);
        (*actions)[b] = spec.setup(*b);
      }
      return cli::Action([actions] {
        for (auto& [b, action] : *actions)
          if (b->parsed()) return action();
        return 2;
      });
    }};

}  // namespace
}  // namespace vobj::bench
