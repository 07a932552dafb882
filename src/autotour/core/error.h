#pragma once

// The error policy of autotour, in one place (STYLE.md, item 8).
//
//  * Bad input (an unreadable or malformed file, a wrong flag, an impossible option) throws
//    InputError carrying *what* is wrong and *where* (a file path, an option name). The CLI catches
//    it once and prints one line, "autotour: error: <what> (<where>)", and exits with code 2.
//  * A broken invariant is a bug: AT_CHECK throws InternalError with file:line, printed by the CLI
//    as "autotour: internal error: ..." with exit code 3.

#include <source_location>
#include <stdexcept>
#include <string>

namespace autotour {

// Where an AT_CHECK failed. std::source_location where the standard library provides it; clang 14
// (the Debian 12 clang used for the fuzz targets, see fuzz/) lacks __builtin_source_location, so
// there the same two fields come from the builtins both compilers have.
#if defined(__cpp_lib_source_location)
using SourceLocation = std::source_location;
#else
class SourceLocation {
 public:
  static constexpr SourceLocation current(const char* file = __builtin_FILE(),
                                          unsigned line = __builtin_LINE()) noexcept {
    SourceLocation l;
    l.file_ = file;
    l.line_ = line;
    return l;
  }
  constexpr const char* file_name() const noexcept { return file_; }
  constexpr unsigned line() const noexcept { return line_; }

 private:
  const char* file_ = "";
  unsigned line_ = 0;
};
#endif

// Bad input from the user or from a file. `what` says what is wrong, `where` where (usually a
// path).
class InputError : public std::runtime_error {
 public:
  InputError(std::string what, std::string where = {});
  const std::string& message() const { return message_; }
  const std::string& where() const { return where_; }

 private:
  std::string message_;
  std::string where_;
};

// A violated invariant: a bug in autotour, never the user's fault.
class InternalError : public std::logic_error {
 public:
  explicit InternalError(const std::string& what) : std::logic_error(what) {}
};

// Formats "<what> (<where>)" or "<what>" when there is no location.
std::string FormatInputError(const InputError& error);

[[noreturn]] void FailCheck(const char* condition, const std::string& message,
                            const SourceLocation& location);

}  // namespace autotour

// AT_CHECK(cond) / AT_CHECK_MSG(cond, msg): fail loudly with file:line when an invariant breaks.
#define AT_CHECK(cond)                                                                    \
  do {                                                                                    \
    if (!(cond)) ::autotour::FailCheck(#cond, {}, ::autotour::SourceLocation::current()); \
  } while (0)
#define AT_CHECK_MSG(cond, msg)                                                              \
  do {                                                                                       \
    if (!(cond)) ::autotour::FailCheck(#cond, (msg), ::autotour::SourceLocation::current()); \
  } while (0)
