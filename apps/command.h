#pragma once
// Sub-commands of `vobj` register themselves at static-initialisation time:
//   static vobj::cli::Registrar reg{"info", "List series and volumes", [](CLI::App& sub) {
//     auto opts = std::make_shared<Opts>(); sub.add_option(...);
//     return [opts] { return run(*opts); };   // exit code
//   }};
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace vobj::cli {

using Action = std::function<int()>;
using Setup = std::function<Action(CLI::App& sub)>;

struct CommandSpec {
  std::string name;
  std::string summary;
  Setup setup;
};

std::vector<CommandSpec>& registry();

struct Registrar {
  Registrar(std::string name, std::string summary, Setup setup);
};

}  // namespace vobj::cli
