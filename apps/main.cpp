// vobj: command-line front end. Every error reaches the user as one line on stderr and a
// non-zero exit code; nothing aborts.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <map>

#include "command.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"

int main(int argc, char** argv) {
  CLI::App app{"VObjects: direct volume rendering of scenes of many intersecting medical volumes", "vobj"};
  app.set_version_flag("--version", std::string("vobj ") + VOBJ_VERSION);
  app.require_subcommand(1);
  int threads = 0;
  app.add_option("--threads", threads, "Worker threads (default: VOBJ_THREADS, OMP_NUM_THREADS or all cores)")
      ->check(CLI::NonNegativeNumber);

  auto& specs = vobj::cli::registry();
  std::sort(specs.begin(), specs.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::map<CLI::App*, vobj::cli::Action> actions;
  for (const auto& spec : specs) {
    CLI::App* sub = app.add_subcommand(spec.name, spec.summary);
    actions[sub] = spec.setup(*sub);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; a bad command line exits 2, as every other typed error.
    return app.exit(e) == 0 ? 0 : 2;
  }
  vobj::setDefaultThreadCount(threads);
  try {
    for (auto& [sub, action] : actions)
      if (sub->parsed()) return action();
  } catch (const vobj::Error& e) {
    std::fprintf(stderr, "vobj: %s: %s\n", e.kind(), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vobj: error: %s\n", e.what());
    return 3;
  }
  return 1;
}
