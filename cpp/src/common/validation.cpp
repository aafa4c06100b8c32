#include "quadrobust/common/validation.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace quadrobust {

std::string format_value(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buf[32];
  // %.17g always round-trips; try shorter forms first so messages stay readable.
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, value);
    if (std::strtod(buf, nullptr) == value) break;
  }
  return buf;
}

void throw_invalid_field(std::string_view owner, std::string_view field, double value,
                         std::string_view rule) {
  std::string msg;
  msg.reserve(owner.size() + field.size() + rule.size() + 32);
  msg.append(owner).append(".").append(field).append(" (").append(format_value(value))
      .append(") must ").append(rule);
  throw std::invalid_argument(msg);
}

void require_finite(std::string_view owner, std::string_view field, double value) {
  if (!std::isfinite(value)) throw_invalid_field(owner, field, value, "be finite");
}

void require_positive(std::string_view owner, std::string_view field, double value) {
  if (!std::isfinite(value) || !(value > 0.0)) {
    throw_invalid_field(owner, field, value, "be finite and > 0");
  }
}

void require_nonnegative(std::string_view owner, std::string_view field, double value) {
  if (!std::isfinite(value) || !(value >= 0.0)) {
    throw_invalid_field(owner, field, value, "be finite and >= 0");
  }
}

void require_in_range(std::string_view owner, std::string_view field, double value,
                      double lo, double hi) {
  if (!std::isfinite(value) || value < lo || value > hi) {
    throw_invalid_field(owner, field, value,
                        "be finite and within [" + format_value(lo) + ", " +
                            format_value(hi) + "]");
  }
}

void require_greater(std::string_view owner, std::string_view field, double value,
                     double bound, std::string_view bound_name) {
  if (!std::isfinite(value) || !(value > bound)) {
    throw_invalid_field(owner, field, value,
                        "be finite and > " + std::string(bound_name) + " (" +
                            format_value(bound) + ")");
  }
}

void require_positive_std(std::string_view owner, std::string_view field, double value) {
  // sqrt(DBL_MIN) and sqrt(DBL_MAX): the range whose squares are normal and finite.
  constexpr double kMin = 1.4916681462400413e-154;
  constexpr double kMax = 1.3407807929942596e154;
  if (!std::isfinite(value) || !(value >= kMin) || !(value <= kMax)) {
    throw_invalid_field(owner, field, value,
                        "be finite and > 0 with a representable variance (value^2 normal: "
                        "1.5e-154 <= value <= 1.3e154)");
  }
}

}  // namespace quadrobust
