#include "autotour/core/error.h"

#include <fmt/format.h>

namespace autotour {
namespace {

// Error messages quote bytes from the input, which may be garbage: keep them on one printable
// line (non-printable bytes as \xNN) and of bounded length.
std::string Printable(const std::string& text, std::size_t max_length = 300) {
  std::string out;
  for (unsigned char c : text) {
    if (out.size() >= max_length) {
      out += "...";
      break;
    }
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else if (c >= 0x80) {
      out += static_cast<char>(c);  // UTF-8 bytes (paths, names) pass through
    } else {
      out += fmt::format("\\x{:02x}", c);
    }
  }
  return out;
}

}  // namespace

InputError::InputError(std::string what, std::string where)
    : std::runtime_error(where.empty()
                             ? Printable(what)
                             : fmt::format("{} ({})", Printable(what), Printable(where, 4096))),
      message_(std::move(what)),
      where_(std::move(where)) {}

std::string FormatInputError(const InputError& error) { return error.what(); }

void FailCheck(const char* condition, const std::string& message, const SourceLocation& location) {
  throw InternalError(fmt::format("check failed: {}{}{} at {}:{}", condition,
                                  message.empty() ? "" : ": ", message, location.file_name(),
                                  location.line()));
}

}  // namespace autotour
