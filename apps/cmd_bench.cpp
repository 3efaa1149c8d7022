// `vobj bench NAME ...`: one sub-command per benchmark (bench_<name>.cpp, registered through
// bench.h), plus the helpers they share for timing and JSON output.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>
#include <sstream>

#include "bench.h"
#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"

extern char** environ;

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

void addDataOption(CLI::App& c, std::string& data) {
  c.add_option("--data", data, std::string("folder of real studies (") + kDataDir + ")");
}

void addStudyOptions(CLI::App& c, StudyOpts& o) {
  addDataOption(c, o.data);
  c.add_flag("--synthetic", o.synthetic, "use the synthetic torso phantom even when the studies are there");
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

std::string findOnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream ss(path ? path : "");
  std::string dir;
  while (std::getline(ss, dir, ':'))
    if (!dir.empty() && access((std::filesystem::path(dir) / name).c_str(), X_OK) == 0)
      return (std::filesystem::path(dir) / name).string();
  return "";
}

int runProgram(const std::vector<std::string>& args, const std::filesystem::path& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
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
