#pragma once
// The result file of `vobj register` (docs/registration.md), as other commands read it:
// "fixedFromMoving", four rows of four numbers, an invertible affine map in patient LPS mm that
// carries the moving volume's points onto the fixed volume's. Errors are SceneErrors naming the
// file and the JSON pointer of the offending value.
#include <filesystem>
#include <string_view>

#include "vobj/core/affine.h"

namespace vobj::render {

// fixedFromMoving of the file's text; `file` only names it in errors.
dmat4 parseRegistrationResult(std::string_view text, const std::filesystem::path& file);

// The same, read from `file` (an IoError when it cannot be read).
dmat4 readRegistrationResult(const std::filesystem::path& file);

}  // namespace vobj::render
