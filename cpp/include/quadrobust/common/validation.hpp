#pragma once
// Checks used by every Params::validate(). Each failure throws
// std::invalid_argument with the owner, field, offending value and the rule,
// e.g. "QuadrotorParams.mass (-1) must be finite and > 0". pybind11 turns
// std::invalid_argument into Python's ValueError.

#include <Eigen/Core>
#include <string>
#include <string_view>

namespace quadrobust {

/// Throws std::invalid_argument("<owner>.<field> (<value>) must <rule>").
[[noreturn]] void throw_invalid_field(std::string_view owner, std::string_view field,
                                      double value, std::string_view rule);

/// Formats a double the way error messages show it (shortest round-trip form).
std::string format_value(double value);

void require_finite(std::string_view owner, std::string_view field, double value);
/// finite and > 0
void require_positive(std::string_view owner, std::string_view field, double value);
/// finite and >= 0
void require_nonnegative(std::string_view owner, std::string_view field, double value);
/// finite and lo <= value <= hi
void require_in_range(std::string_view owner, std::string_view field, double value,
                      double lo, double hi);
/// finite and value > bound
void require_greater(std::string_view owner, std::string_view field, double value,
                     double bound, std::string_view bound_name);
/// A standard deviation (or density) whose square a filter uses as a variance: finite,
/// > 0, and value^2 a normal, finite double (1.5e-154 <= value <= 1.3e154). Smaller ones
/// square to 0 (or a denormal) and make the variance zero, larger ones overflow to inf.
void require_positive_std(std::string_view owner, std::string_view field, double value);

/// Element-wise checks on fixed-size vectors; the field is reported as field[i].
template <typename Derived>
void require_finite(std::string_view owner, std::string_view field,
                    const Eigen::MatrixBase<Derived>& v) {
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    require_finite(owner, std::string(field) + "[" + std::to_string(i) + "]", v(i));
  }
}
template <typename Derived>
void require_nonnegative(std::string_view owner, std::string_view field,
                         const Eigen::MatrixBase<Derived>& v) {
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    require_nonnegative(owner, std::string(field) + "[" + std::to_string(i) + "]", v(i));
  }
}
template <typename Derived>
void require_positive(std::string_view owner, std::string_view field,
                      const Eigen::MatrixBase<Derived>& v) {
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    require_positive(owner, std::string(field) + "[" + std::to_string(i) + "]", v(i));
  }
}

}  // namespace quadrobust
