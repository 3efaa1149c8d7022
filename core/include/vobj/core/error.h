#pragma once
// Typed errors for bad user input. Every error carries the context a user needs to find the
// problem: the file, the DICOM tag, the JSON pointer. Invariants of our own code use VOBJ_CHECK.
#include <stdexcept>
#include <string>
#include <utility>

namespace vobj {

struct ErrorContext {
  // A constructor (not an aggregate) so that {path} and {path, tag} name what they give.
  ErrorContext(std::string p = {}, std::string t = {}, std::string pointer = {})
      : path(std::move(p)), tag(std::move(t)), jsonPointer(std::move(pointer)) {}
  std::string path;         // file or folder involved, if any
  std::string tag;          // DICOM tag as "(gggg,eeee) Keyword", if any
  std::string jsonPointer;  // RFC 6901 pointer into a scene/JSON file, if any
};

// Base of every error VObjects throws on purpose. what() is one line:
// "<path>: <tag>: <pointer>: <message>" with the empty parts left out.
class Error : public std::runtime_error {
 public:
  explicit Error(std::string message, ErrorContext context = {});
  const std::string& message() const { return message_; }
  const ErrorContext& context() const { return context_; }
  virtual const char* kind() const { return "error"; }

 private:
  std::string message_;
  ErrorContext context_;
};

// A file or folder could not be read or does not form what was asked (I/O, format).
class IoError : public Error {
 public:
  using Error::Error;
  const char* kind() const override { return "io error"; }
};
// A DICOM file is malformed or uses something we do not support (transfer syntax, tag value).
class DicomError : public IoError {
 public:
  using IoError::IoError;
  const char* kind() const override { return "dicom error"; }
};
// A scene or other JSON document is malformed; context().jsonPointer names where.
class SceneError : public Error {
 public:
  using Error::Error;
  const char* kind() const override { return "scene error"; }
};
// Geometry that cannot be used: singular or non-finite transforms, degenerate grids.
class GeometryError : public Error {
 public:
  using Error::Error;
  const char* kind() const override { return "geometry error"; }
};
// Bad arguments to a library call or the command line.
class ArgumentError : public Error {
 public:
  using Error::Error;
  const char* kind() const override { return "argument error"; }
};

// Internal invariant violated: a bug in VObjects, never bad input.
[[noreturn]] void checkFailed(const char* expr, const char* file, int line, const std::string& msg);

}  // namespace vobj

#define VOBJ_CHECK(expr, msg)                                               \
  do {                                                                      \
    if (!(expr)) ::vobj::checkFailed(#expr, __FILE__, __LINE__, (msg));     \
  } while (0)
