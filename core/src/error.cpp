#include "vobj/core/error.h"

#include <cstdio>
#include <cstdlib>

namespace vobj {
namespace {
std::string compose(const std::string& message, const ErrorContext& c) {
  std::string s;
  for (const std::string* part : {&c.path, &c.tag, &c.jsonPointer}) {
    if (!part->empty()) s += *part + ": ";
  }
  return s + message;
}
}  // namespace

Error::Error(std::string message, ErrorContext context)
    : std::runtime_error(compose(message, context)), message_(std::move(message)), context_(std::move(context)) {}

void checkFailed(const char* expr, const char* file, int line, const std::string& msg) {
  std::fprintf(stderr, "vobj internal check failed: %s at %s:%d: %s\n", expr, file, line, msg.c_str());
  std::abort();
}

}  // namespace vobj
