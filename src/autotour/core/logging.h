#pragma once

// Logging goes to stderr through spdlog. Warnings are for anomalies that were also handled
// (a fallback colour, a header count that disagreed with the file); errors are thrown, not logged.

#include <spdlog/spdlog.h>

namespace autotour {

enum class LogLevel { kQuiet, kWarn, kInfo, kDebug };

// Sets the global level (default kInfo); kQuiet silences warnings too.
void SetLogLevel(LogLevel level);

}  // namespace autotour
