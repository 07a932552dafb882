#include "autotour/core/logging.h"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace autotour {

namespace {
std::shared_ptr<spdlog::logger> MakeStderrLogger() {
  auto logger = spdlog::stderr_color_mt("autotour");
  logger->set_pattern("autotour: %^%l%$: %v");
  return logger;
}
}  // namespace

void SetLogLevel(LogLevel level) {
  static const auto logger = [] {
    auto l = MakeStderrLogger();
    spdlog::set_default_logger(l);
    return l;
  }();
  switch (level) {
    case LogLevel::kQuiet: logger->set_level(spdlog::level::err); break;
    case LogLevel::kWarn: logger->set_level(spdlog::level::warn); break;
    case LogLevel::kInfo: logger->set_level(spdlog::level::info); break;
    case LogLevel::kDebug: logger->set_level(spdlog::level::debug); break;
  }
}

}  // namespace autotour
