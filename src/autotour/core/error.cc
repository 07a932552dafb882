#include "autotour/core/error.h"

#include <fmt/format.h>

namespace autotour {

InputError::InputError(std::string what, std::string where)
    : std::runtime_error(where.empty() ? what : fmt::format("{} ({})", what, where)),
      message_(std::move(what)),
      where_(std::move(where)) {}

std::string FormatInputError(const InputError& error) { return error.what(); }

void FailCheck(const char* condition, const std::string& message,
               const std::source_location& location) {
  throw InternalError(fmt::format("check failed: {}{}{} at {}:{}", condition,
                                  message.empty() ? "" : ": ", message, location.file_name(),
                                  location.line()));
}

}  // namespace autotour
