#include "vkslam/engine/field_check.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "vkslam/engine/error.h"

namespace vkslam {

std::string FormatFieldValue(double value) {
  // The shortest text that reads back to the same value; a value a float holds exactly is
  // printed as that float (0.08f as "0.08", not "0.0799999982").
  const bool is_float = !std::isfinite(value) || double(float(value)) == value;
  char text[32];
  for (int digits = 6; digits <= 17; ++digits) {
    std::snprintf(text, sizeof(text), "%.*g", digits, value);
    const double back = std::strtod(text, nullptr);
    if (is_float ? float(back) == float(value) : back == value) break;
  }
  return text;
}

FieldCheck& FieldCheck::Rule(bool ok, const char* field, std::string_view value,
                             std::string_view rule) {
  if (!failed() && !ok) {
    problem_ =
        std::string(owner_) + "::" + field + " = " + std::string(value) + " " + std::string(rule);
  }
  return *this;
}

// Every check below tests first and builds text only for the first broken rule: Validate()
// runs on each evaluation of a solver iteration and must cost nanoseconds when all is well.

FieldCheck& FieldCheck::Rule(bool ok, const char* field, double value, std::string_view rule) {
  if (failed() || ok) return *this;
  return Rule(false, field, FormatFieldValue(value), rule);
}

FieldCheck& FieldCheck::Positive(const char* field, double value) {
  if (failed() || (std::isfinite(value) && value > 0.0)) return *this;
  return Rule(false, field, value, "must be finite and > 0");
}

FieldCheck& FieldCheck::NonNegative(const char* field, double value) {
  if (failed() || (std::isfinite(value) && value >= 0.0)) return *this;
  return Rule(false, field, value, "must be finite and >= 0");
}

FieldCheck& FieldCheck::InRange(const char* field, long long value, long long lo, long long hi) {
  if (failed() || (value >= lo && value <= hi)) return *this;
  return Rule(false, field, std::to_string(value),
              "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

FieldCheck& FieldCheck::InHalfOpenAbove(const char* field, double value, double lo, double hi) {
  if (failed() || (value > lo && value <= hi)) return *this;
  return Rule(false, field, value,
              "must be in (" + FormatFieldValue(lo) + ", " + FormatFieldValue(hi) + "]");
}

FieldCheck& FieldCheck::InHalfOpenBelow(const char* field, double value, double lo, double hi) {
  if (failed() || (value >= lo && value < hi)) return *this;
  return Rule(false, field, value,
              "must be in [" + FormatFieldValue(lo) + ", " + FormatFieldValue(hi) + ")");
}

FieldCheck& FieldCheck::InClosed(const char* field, double value, double lo, double hi) {
  if (failed() || (value >= lo && value <= hi)) return *this;
  return Rule(false, field, value,
              "must be in [" + FormatFieldValue(lo) + ", " + FormatFieldValue(hi) + "]");
}

FieldCheck& FieldCheck::Above(const char* field, double value, const char* lower_field,
                              double lower) {
  if (failed() || (std::isfinite(value) && value > lower)) return *this;
  return Rule(false, field, value,
              std::string("must be finite and > ") + lower_field + " = " + FormatFieldValue(lower));
}

FieldCheck& FieldCheck::Nested(const char* field, const std::string& nested_problem) {
  if (failed() || nested_problem.empty()) return *this;
  // "Inner::x = 1 must ..." -> "Owner::field.x = 1 must ..."
  const size_t colons = nested_problem.find("::");
  const std::string rest =
      colons == std::string::npos ? ": " + nested_problem : "." + nested_problem.substr(colons + 2);
  problem_ = std::string(owner_) + "::" + field + rest;
  return *this;
}

void ThrowIfInvalid(const std::string& problem) {
  if (!problem.empty()) ThrowInvalidArgument(problem);
}

}  // namespace vkslam
