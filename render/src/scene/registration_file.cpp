#include "vobj/render/scene/registration_file.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <iterator>
#include <string>

#include "vobj/core/error.h"

namespace vobj::render {

dmat4 parseRegistrationResult(std::string_view text, const std::filesystem::path& file) {
  using nlohmann::json;
  const std::string name = file.string();
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw SceneError(std::string("not JSON: ") + e.what(), {name});
  }
  const std::string ptr = "/fixedFromMoving";
  if (!j.is_object() || !j.contains("fixedFromMoving"))
    throw SceneError("no \"fixedFromMoving\" (the output of vobj register)", {name, "", ptr});
  const json& rows = j["fixedFromMoving"];
  if (!rows.is_array() || rows.size() != 4) throw SceneError("expected 4 rows of 4 numbers", {name, "", ptr});
  dmat4 m(1.0);
  for (int r = 0; r < 4; ++r) {
    const std::string rp = ptr + "/" + std::to_string(r);
    if (!rows[r].is_array() || rows[r].size() != 4) throw SceneError("expected a row of 4 numbers", {name, "", rp});
    for (int c = 0; c < 4; ++c) {
      const json& x = rows[r][c];
      if (!x.is_number() || !std::isfinite(x.get<double>()))
        throw SceneError("expected a finite number", {name, "", rp + "/" + std::to_string(c)});
      m[c][r] = x.get<double>();
    }
  }
  if (!isAffine(m, 1e-9)) throw SceneError("the last row is not 0 0 0 1: not an affine map", {name, "", ptr + "/3"});
  try {
    invertAffine(m, "fixedFromMoving");
  } catch (const GeometryError& e) {
    throw SceneError(e.message(), {name, "", ptr});
  }
  return m;
}

dmat4 readRegistrationResult(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw IoError("cannot read the registration file", {file.string()});
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  if (in.bad()) throw IoError("cannot read the registration file", {file.string()});
  return parseRegistrationResult(text, file);
}

}  // namespace vobj::render
