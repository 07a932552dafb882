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

// Bad input from the user or from a file. `what` says what is wrong, `where` where (usually a path).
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
                            const std::source_location& location);

}  // namespace autotour

// AT_CHECK(cond) / AT_CHECK_MSG(cond, msg): fail loudly with file:line when an invariant breaks.
#define AT_CHECK(cond)                                                              \
  do {                                                                              \
    if (!(cond)) ::autotour::FailCheck(#cond, {}, std::source_location::current()); \
  } while (0)
#define AT_CHECK_MSG(cond, msg)                                                      \
  do {                                                                               \
    if (!(cond)) ::autotour::FailCheck(#cond, (msg), std::source_location::current()); \
  } while (0)
