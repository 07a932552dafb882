#include "autotour/tour/config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <optional>
#include <set>
#include <string>
#include <vector>

#include "autotour/core/enum_names.h"
#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour::tour {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

std::string ErrorOf(const json& j) {
  TourConfig c;
  try {
    ApplyConfigJson(j, &c, "cfg.json");
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "cfg.json");
    return e.message();
  }
  return "";
}

TEST(Config, DefaultsAreValidAndEveryOptionIsDocumented) {
  std::string why;
  EXPECT_TRUE(TourConfig{}.Check(&why)) << why;
  std::set<std::string> keys;
  for (const ConfigOption& o : ConfigOptions()) {
    EXPECT_TRUE(keys.insert(o.key).second) << "duplicate " << o.key;
    EXPECT_FALSE(o.help.empty()) << o.key;
  }
  EXPECT_GE(keys.size(), 30u);
}

// Catches an enum value or option added to a module but not to the table (its get gives null).
TEST(Config, EveryOptionReadsBackItsOwnValue) {
  const TourConfig defaults;
  for (const ConfigOption& o : ConfigOptions()) {
    const json value = o.get(defaults);
    EXPECT_FALSE(value.is_null()) << o.key;
    TourConfig c;
    EXPECT_NO_THROW(o.set(value, &c, "x")) << o.key;
    EXPECT_EQ(o.get(c), value) << o.key;
  }
}

TEST(Config, JsonRoundTrips) {
  TourConfig c;
  c.explorer.mode = control::Mode::kMinimise;
  c.explorer.controller.flow = 1.75;
  c.explorer.entropy.spline = features::SplineOrder::kQuadratic;
  c.explorer.render.far = 50.0;
  c.spacing.seed = 99;
  c.recording.fps = 30;
  TourConfig d;
  ApplyConfigJson(ConfigToJson(c), &d, "x");
  EXPECT_EQ(ConfigToJson(d), ConfigToJson(c));
  EXPECT_EQ(d.explorer.mode, control::Mode::kMinimise);
  EXPECT_EQ(d.spacing.seed, 99u);
  // Infinity, which JSON lacks, is "inf".
  EXPECT_EQ(ConfigToJson(TourConfig{})["render"]["far"], "inf");
}

TEST(Config, CommentedPrintoutIsAValidConfigOfTheSameValues) {
  TourConfig c;
  c.explorer.steps = 77;
  c.obstacles.radius = 0.5;
  const std::string text = FormatConfigWithComments(c);
  EXPECT_THAT(text, HasSubstr("// default 3.0, px/step: mean optical flow C"));
  const json j = json::parse(text, nullptr, true, /*ignore_comments=*/true);
  EXPECT_EQ(j, ConfigToJson(c));
  const std::string path = autotour::testing::WriteTempFile("c.json", text);
  TourConfig d;
  ReadConfigFile(path, &d);
  EXPECT_EQ(d.explorer.steps, 77);
  EXPECT_EQ(d.obstacles.radius, 0.5);
}

TEST(Config, NestedAndDottedKeys) {
  TourConfig c;
  ApplyConfigJson(json::parse(R"({"controller": {"flow": 2}, "entropy.bins": 16, "mode": "max"})"),
                  &c, "x");
  EXPECT_EQ(c.explorer.controller.flow, 2.0);
  EXPECT_EQ(c.explorer.entropy.bins, 16);
  EXPECT_EQ(c.explorer.mode, control::Mode::kMaximise);
}

TEST(Config, ErrorsNameTheKey) {
  EXPECT_EQ(ErrorOf(json::parse(R"({"controller": {"flw": 2}})")),
            "unknown option 'controller.flw'");
  EXPECT_EQ(ErrorOf(json::parse(R"({"nonsense": 1})")), "unknown option 'nonsense'");
  EXPECT_THAT(ErrorOf(json::parse(R"({"steps": "ten"})")), HasSubstr("'steps' must be an integer"));
  EXPECT_THAT(ErrorOf(json::parse(R"({"steps": 1.5})")), HasSubstr("'steps'"));
  EXPECT_THAT(ErrorOf(json::parse(R"({"mode": "sideways"})")), HasSubstr("max|min|alternate"));
  EXPECT_THAT(ErrorOf(json::parse(R"({"tour": {"frames": 1}})")), HasSubstr("true or false"));
  EXPECT_THAT(ErrorOf(json::parse(R"({"controller": 3})")), HasSubstr("must be an object"));
  EXPECT_THAT(ErrorOf(json::parse(R"({"spacing": {"seed": -1}})")), HasSubstr("'spacing.seed'"));
  EXPECT_THAT(ErrorOf(json::parse("[1]")), HasSubstr("object"));
}

TEST(Config, FileErrorsAreOneLine) {
  TourConfig c;
  const std::string bad = autotour::testing::WriteTempFile("bad.json", "{\"steps\": 3,,}");
  try {
    ReadConfigFile(bad, &c);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), bad);
    EXPECT_THAT(e.message(), HasSubstr("not valid JSON"));
    EXPECT_EQ(e.message().find('\n'), std::string::npos);
  }
  EXPECT_THROW(ReadConfigFile("/nonexistent/c.json", &c), InputError);
}

TEST(Config, ParseConfigJsonFromText) {
  // The in-memory entry point of ReadConfigJson (used by fuzz/config_fuzz.cc).
  const json j = ParseConfigJson("// comment\n{\"steps\": 7 /* c */}", "mem");
  TourConfig c;
  ApplyConfigJson(j, &c, "mem");
  EXPECT_EQ(c.explorer.steps, 7);
  // {"steps": 1e4073709551615} is out_of_range in nlohmann (number overflow), not a parse_error:
  // found by fuzz/config_fuzz, it escaped as an unknown exception.
  const std::vector<std::string> bad = {"",
                                        "{",
                                        "[1, 2]",
                                        "\"text\"",
                                        std::string("{\0}", 3),
                                        "{\"steps\": 1844674e4073709551615}",
                                        "{\"render.far\": -1e400}"};
  for (const std::string& text : bad) {
    try {
      ParseConfigJson(text, "mem");
      ADD_FAILURE() << "accepted '" << text << "'";
    } catch (const InputError& e) {
      EXPECT_EQ(e.where(), "mem");
      EXPECT_EQ(e.message().find('\n'), std::string::npos);
    }
  }
}

TEST(Config, CheckReportsTheSection) {
  TourConfig c;
  c.recording.fps = -1;
  std::string why;
  EXPECT_FALSE(c.Check(&why));
  EXPECT_THAT(why, ::testing::StartsWith("tour: "));
  c = TourConfig{};
  c.obstacles.radius = 0;
  EXPECT_FALSE(c.Check(&why));
  EXPECT_THAT(why, ::testing::StartsWith("obstacles: "));
}

// Every enum an option names has one table of names (core/enum_names.h): ToString and Parse<Enum>
// agree with it both ways, and a config file takes exactly those names.
template <typename E, std::size_t N, typename ToName, typename Parse>
void ExpectNamesRoundTrip(const EnumName<E> (&table)[N], ToName to_name, Parse parse) {
  for (const EnumName<E>& e : table) {
    EXPECT_STREQ(to_name(e.value), e.name);
    EXPECT_EQ(parse(e.name), std::optional<E>(e.value)) << e.name;
  }
  EXPECT_EQ(parse("no such name"), std::nullopt);
}

TEST(Config, EnumNamesRoundTrip) {
  using namespace control;
  ExpectNamesRoundTrip(
      kModeNames, [](Mode v) { return ToString(v); }, ParseMode);
  ExpectNamesRoundTrip(
      kPhaseNames, [](Phase v) { return ToString(v); }, ParsePhase);
  ExpectNamesRoundTrip(
      kLeaveNames, [](Leave v) { return ToString(v); }, ParseLeave);
  ExpectNamesRoundTrip(
      kStyleNames, [](Style v) { return ToString(v); }, ParseStyle);
  ExpectNamesRoundTrip(
      kTerminationNames, [](Termination v) { return ToString(v); }, ParseTermination);
  ExpectNamesRoundTrip(
      features::kSplineOrderNames, [](features::SplineOrder v) { return features::ToString(v); },
      features::ParseSplineOrder);
  ExpectNamesRoundTrip(
      features::kHessianTermsNames, [](features::HessianTerms v) { return features::ToString(v); },
      features::ParseHessianTerms);
  ExpectNamesRoundTrip(
      features::kGradientFilterNames,
      [](features::GradientFilter v) { return features::ToString(v); },
      features::ParseGradientFilter);
  for (const EnumName<Mode>& e : kModeNames) {
    TourConfig c;
    ApplyConfigJson(json{{"mode", e.name}}, &c, "cfg.json");
    EXPECT_EQ(c.explorer.mode, e.value);
  }
  EXPECT_EQ(ValueOrThrow(kStyleNames, "walk", "--style"), Style::kWalk);
  try {
    ValueOrThrow(kStyleNames, "run", "--style");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.message(), "'run' is not one of: fly, walk");
    EXPECT_EQ(e.where(), "--style");
  }
}

}  // namespace
}  // namespace autotour::tour
