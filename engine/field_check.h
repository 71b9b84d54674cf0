// FieldCheck: how every options struct's Validate() finds its first broken rule and names it.
//
//   std::string RgbdAlignmentOptions::Validate() const {
//     return FieldCheck("RgbdAlignmentOptions")
//         .Positive("max_distance_m", max_distance_m)
//         .InRange("max_normal_angle_deg", max_normal_angle_deg, "(0, 180]", ...)
//         .Nested("photometric", photometric.Validate())
//         .problem();
//   }
//
// The message reads "RgbdAlignmentOptions::max_distance_m = -1 must be finite and > 0"; the
// first broken rule wins, later checks are skipped. An empty problem() means valid.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "vkslam/engine/enum_names.h"

namespace vkslam {

class FieldCheck {
 public:
  explicit FieldCheck(const char* owner) : owner_(owner) {}  // a literal: the struct's name

  // finite and > 0
  FieldCheck& Positive(const char* field, double value);
  // finite and >= 0
  FieldCheck& NonNegative(const char* field, double value);
  // integer in [lo, hi]
  FieldCheck& InRange(const char* field, long long value, long long lo, long long hi);
  // lo < value <= hi (finite)
  FieldCheck& InHalfOpenAbove(const char* field, double value, double lo, double hi);
  // lo <= value < hi (finite)
  FieldCheck& InHalfOpenBelow(const char* field, double value, double lo, double hi);
  // lo <= value <= hi (finite)
  FieldCheck& InClosed(const char* field, double value, double lo, double hi);
  // finite and > another field's value (a range's upper end): "must be finite and >
  // <lower_field> = <lower>".
  FieldCheck& Above(const char* field, double value, const char* lower_field, double lower);
  // Any other rule: `ok` false records "<owner>::<field> = <value> <rule>".
  // (string_view: a passing rule costs no allocation.)
  FieldCheck& Rule(bool ok, const char* field, std::string_view value, std::string_view rule);
  FieldCheck& Rule(bool ok, const char* field, double value, std::string_view rule);
  // An enum field must hold a value of its name table (engine/enum_names.h), not an integer
  // cast from outside it: "<owner>::<field> = 7 is not a(n) <type_name> value".
  template <typename E>
  FieldCheck& NamedValue(const char* field, E value, const char* type_name) {
    if (failed() || IsNamedValue(value)) return *this;
    const bool vowel = std::string_view("AEIOU").find(type_name[0]) != std::string_view::npos;
    return Rule(false, field, std::to_string(int(value)),
                std::string(vowel ? "is not an " : "is not a ") + type_name + " value");
  }
  // An enum field must hold one of `allowed` (what this consumer implements): "<owner>::<field>
  // = cauchy is not one <implementer> (l2, huber or student-t)", e.g. implementer "ICP
  // implements".
  template <typename E, size_t N>
  FieldCheck& OneOf(const char* field, E value, const E (&allowed)[N], const char* implementer) {
    if (failed()) return *this;
    for (E a : allowed) {
      if (a == value) return *this;
    }
    return Rule(false, field, EnumName(value),
                std::string("is not one ") + implementer + " (" +
                    internal::JoinAlternatives(NamesOf(allowed)) + ")");
  }
  // A member struct's own Validate() result; its "Inner::" prefix becomes "<owner>::<field>.".
  FieldCheck& Nested(const char* field, const std::string& nested_problem);

  const std::string& problem() const { return problem_; }

 private:
  bool failed() const { return !problem_.empty(); }

  const char* owner_;
  std::string problem_;
};

// How FieldCheck prints a number: the shortest text that reads back to it ("0.02", "1e-05",
// "inf", "nan"; a float-valued one as the float).
std::string FormatFieldValue(double value);

// Throws Error (kInvalidArgument) with `problem` unless it is empty: turns a Validate() result
// into the library's exception at the call that uses the options.
void ThrowIfInvalid(const std::string& problem);

}  // namespace vkslam
