// Error messages name the owner, field, value and rule.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {
namespace {

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no exception)";
}

TEST(Validation, MessagesNameFieldValueAndRule) {
  EXPECT_EQ(message_of([] { require_positive("P", "mass", -2.5); }), "P.mass (-2.5) must be finite and > 0");
  EXPECT_EQ(message_of([] { require_nonnegative("P", "drag", std::nan("")); }),
            "P.drag (nan) must be finite and >= 0");
  EXPECT_EQ(message_of([] { require_in_range("P", "h", 400.0, 3.048, 304.8); }),
            "P.h (400) must be finite and within [3.048, 304.8]");
  EXPECT_EQ(message_of([] { require_greater("P", "max", 1.0, 2.0, "min"); }),
            "P.max (1) must be finite and > min (2)");
  EXPECT_EQ(message_of([] { require_finite("P", "v", Eigen::Vector3d(1, INFINITY, 0)); }),
            "P.v[1] (inf) must be finite");
}

TEST(Validation, AcceptsValidValues) {
  EXPECT_NO_THROW(require_positive("P", "a", 1e-300));
  EXPECT_NO_THROW(require_nonnegative("P", "a", 0.0));
  EXPECT_NO_THROW(require_in_range("P", "a", 3.048, 3.048, 304.8));
}

TEST(Validation, FormatValueRoundTrips) {
  for (double v : {0.1, 1.15, 3.13e-5, 1.0 / 3.0, -2.5e10}) {
    EXPECT_EQ(std::stod(format_value(v)), v);
  }
  EXPECT_EQ(format_value(0.1), "0.1");
}

TEST(Validation, PositiveStdNeedsANormalFiniteSquare) {
  // The range is exactly the one whose squares are normal and finite.
  for (double ok : {1.5e-154, 1e-100, 0.01, 1e100, 1.3e154}) {
    EXPECT_EQ(message_of([&] { require_positive_std("P", "s", ok); }), "(no exception)") << ok;
    EXPECT_TRUE(std::isnormal(ok * ok)) << ok;
  }
  for (double bad : {0.0, -1.0, 1e-160, 1e-300, 1.4e154, 1e300, std::nan(""), HUGE_VAL}) {
    EXPECT_NE(message_of([&] { require_positive_std("P", "s", bad); }).find("P.s ("), std::string::npos) << bad;
    if (bad > 0.0 && std::isfinite(bad)) {
      EXPECT_FALSE(std::isnormal(bad * bad)) << bad;
    }
  }
  EXPECT_EQ(message_of([] { require_positive_std("P", "s", 1e-300); }),
            "P.s (1e-300) must be finite and > 0 with a representable variance (value^2 normal: "
            "1.5e-154 <= value <= 1.3e154)");
}

}  // namespace
}  // namespace quadrobust
