#pragma once

// One table per enum of the names its values have in options, outputs and on the command line.
// Each module keeps its enum's table next to the enum and writes its ToString / Parse<Enum> with
// NameOf / ValueOf, so that a name is written once: the config file, the CLI's choices
// (NameList for CLI11's IsMember) and the outputs all read the same table.
//
//   inline constexpr EnumName<Style> kStyleNames[] = {{Style::kFly, "fly"}, {Style::kWalk,
//   "walk"}}; const char* ToString(Style s) { return NameOf(kStyleNames, s); }

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "autotour/core/error.h"

namespace autotour {

template <typename E>
struct EnumName {
  E value;
  const char* name;
};

// The name of `value` in `table`, `missing` when the table does not list it.
template <typename E, std::size_t N>
constexpr const char* NameOf(const EnumName<E> (&table)[N], E value, const char* missing = "?") {
  for (const EnumName<E>& e : table) {
    if (e.value == value) return e.name;
  }
  return missing;
}

// The value named `name` in `table` (exact match), nullopt when none is.
template <typename E, std::size_t N>
constexpr std::optional<E> ValueOf(const EnumName<E> (&table)[N], std::string_view name) {
  for (const EnumName<E>& e : table) {
    if (name == e.name) return e.value;
  }
  return std::nullopt;
}

// The names in table order (CLI11's IsMember takes them).
template <typename E, std::size_t N>
std::vector<std::string> NameList(const EnumName<E> (&table)[N]) {
  std::vector<std::string> names;
  for (const EnumName<E>& e : table) names.emplace_back(e.name);
  return names;
}

// The names joined by `separator` ("max|min|alternate": the choices in a message or a config's
// unit column).
template <typename E, std::size_t N>
std::string JoinNames(const EnumName<E> (&table)[N], std::string_view separator = "|") {
  std::string joined;
  for (const EnumName<E>& e : table) {
    if (!joined.empty()) joined += separator;
    joined += e.name;
  }
  return joined;
}

// The value named `name` in `table`; throws InputError("'name' is not one of: a, b, c", where)
// when none is (a CLI flag's or a file's value).
template <typename E, std::size_t N>
E ValueOrThrow(const EnumName<E> (&table)[N], std::string_view name, const std::string& where) {
  if (const std::optional<E> value = ValueOf(table, name)) return *value;
  throw InputError("'" + std::string(name) + "' is not one of: " + JoinNames(table, ", "), where);
}

}  // namespace autotour
