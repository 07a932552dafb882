// libFuzzer target: the config parser of `autotour explore --config FILE` on arbitrary text:
// ParseConfigJson, ApplyConfigJson and TourConfig::Check. Accepted outcomes: an InputError, or a
// config that Check judges (either way) and that survives ConfigToJson -> ApplyConfigJson
// unchanged. Seeds: fuzz/seeds/config/ (scripts/fuzz.sh).

#include <cstdlib>
#include <string>
#include <string_view>

#include "autotour/core/error.h"
#include "autotour/core/logging.h"
#include "autotour/tour/config.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  autotour::SetLogLevel(autotour::LogLevel::kQuiet);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace autotour::tour;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  TourConfig config;
  try {
    ApplyConfigJson(ParseConfigJson(text, "fuzz.json"), &config, "fuzz.json");
  } catch (const autotour::InputError&) {
    return 0;
  }
  std::string why;
  if (!config.Check(&why) && why.empty()) std::abort();  // a refusal must say why
  // What was read writes back and reads again to the same JSON (summary.json relies on it).
  const nlohmann::json written = ConfigToJson(config);
  TourConfig again;
  ApplyConfigJson(written, &again, "fuzz.json");
  if (ConfigToJson(again) != written) std::abort();
  return 0;
}
