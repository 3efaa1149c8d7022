#pragma once
// Every file VObjects writes goes through writeFileAtomically: the bytes go to a new temporary
// file in the target's folder, which is flushed to disk and then renamed over the target. A write
// that fails (disk full, a file size limit, an exception in the writer) or is interrupted (the
// process killed, the machine losing power) leaves the previous file as it was, never a truncated
// one: a radiologist's scene file or a converted study is either the old one or the new one.
#include <filesystem>
#include <functional>
#include <string_view>
#include <vector>

namespace vobj {

// Calls write(tmp) with the path of a new, empty file in target's folder, then makes it the
// target in one rename. The new file gets the mode of the file it replaces (0666 minus the umask
// when there is none). A symbolic link as target is followed: the file it names is replaced.
// Targets that exist and are not regular files (/dev/null, a pipe) are written directly.
// Throws IoError naming target when the file cannot be created, written, flushed or renamed; the
// temporary file is removed and the target left untouched on every error, also when write throws
// (its exception is rethrown). A killed process can leave the temporary file behind, named
// ".NAME.tmp-*" beside the target.
void writeFileAtomically(const std::filesystem::path& target,
                         const std::function<void(const std::filesystem::path& tmp)>& write);

// The same for bytes in memory.
void writeFileAtomically(const std::filesystem::path& target, std::string_view bytes);

// Throws ArgumentError naming output when it is the same file as one of inputs (the same path, or
// a link or another path to the same file): an output must never replace what it is made from.
void refuseOutputOverInput(const std::filesystem::path& output, const std::vector<std::filesystem::path>& inputs);

}  // namespace vobj
