// The words for each public enum, written once beside the enum, so that the library's
// messages, the CLI's flags, the bench's JSON and (later) the Python bindings print and parse
// the same spelling.
//
// Beside an enum E, specialise EnumNames<E> with
//   static constexpr const char* kWhat = "robust loss";     // used in parse errors
//   static constexpr NamedValue<E> kTable[] = {{E::kA, "a"}, ...};
// then EnumName(E), ParseEnum<E>(text) and EnumNameList<E>() work for it.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "vkslam/engine/error.h"

namespace vkslam {

template <typename E>
struct NamedValue {
  E value;
  const char* name;
};

template <typename E>
struct EnumNames;  // specialised beside each enum

// The enum's word; "?" for a value outside the table (e.g. a cast integer).
template <typename E>
const char* EnumName(E value) {
  for (const NamedValue<E>& entry : EnumNames<E>::kTable) {
    if (entry.value == value) return entry.name;
  }
  return "?";
}

// Every word, in table order (e.g. for a CLI flag's allowed values).
template <typename E>
std::vector<std::string> EnumNameList() {
  std::vector<std::string> names;
  for (const NamedValue<E>& entry : EnumNames<E>::kTable) names.emplace_back(entry.name);
  return names;
}

// Whether `value` is in E's table (false for an integer cast from outside the enum).
template <typename E>
bool IsNamedValue(E value) {
  for (const NamedValue<E>& entry : EnumNames<E>::kTable) {
    if (entry.value == value) return true;
  }
  return false;
}

// The words of a subset of E's values (e.g. the losses one term implements), in its order.
template <typename E, size_t N>
std::vector<std::string> NamesOf(const E (&values)[N]) {
  std::vector<std::string> names;
  for (E value : values) names.emplace_back(EnumName(value));
  return names;
}

namespace internal {
// "a, b or c".
std::string JoinAlternatives(const std::vector<std::string>& names);
bool EqualsIgnoringCase(const std::string& a, const char* b);
}  // namespace internal

// Parses a word of E's table, ignoring case; throws Error (kInvalidArgument) naming the text
// and the accepted words otherwise.
template <typename E>
E ParseEnum(const std::string& text) {
  for (const NamedValue<E>& entry : EnumNames<E>::kTable) {
    if (internal::EqualsIgnoringCase(text, entry.name)) return entry.value;
  }
  ThrowInvalidArgument("unknown " + std::string(EnumNames<E>::kWhat) + " '" + text +
                       "' (expected " + internal::JoinAlternatives(EnumNameList<E>()) + ")");
}

}  // namespace vkslam
