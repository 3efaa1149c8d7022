// A `vobj register` result file (parseRegistrationResult), as `vobj scene fusion --registration`
// reads it. Oracle: a typed error, or a finite invertible affine map that, written back as rows
// the way `vobj register` writes them, parses to the same matrix bit for bit.
#include <nlohmann/json.hpp>

#include <cmath>

#include "fuzz_support.h"
#include "vobj/core/affine.h"
#include "vobj/core/error.h"
#include "vobj/render/scene/registration_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::filesystem::path file = "/fuzz/registration.json";
  vobj::dmat4 m;
  try {
    m = vobj::render::parseRegistrationResult(text, file);
  } catch (const vobj::Error&) {
    return 0;
  }
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) VOBJ_FUZZ_CHECK(std::isfinite(m[c][r]), "finite matrix");
  VOBJ_FUZZ_CHECK(vobj::isAffine(m, 1e-9), "affine");
  (void)vobj::invertAffine(m, "fixedFromMoving");  // throws (an uncaught error: a crash) when singular
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m[0][r], m[1][r], m[2][r], m[3][r]});
  const nlohmann::json doc = {{"fixedFromMoving", rows}};
  const vobj::dmat4 again = vobj::render::parseRegistrationResult(doc.dump(), file);
  VOBJ_FUZZ_CHECK(again == m, "matrix round trip");
  return 0;
}
