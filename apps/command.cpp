#include "command.h"

namespace vobj::cli {

std::vector<CommandSpec>& registry() {
  static std::vector<CommandSpec> r;
  return r;
}

Registrar::Registrar(std::string name, std::string summary, Setup setup) {
  registry().push_back({std::move(name), std::move(summary), std::move(setup)});
}

}  // namespace vobj::cli
