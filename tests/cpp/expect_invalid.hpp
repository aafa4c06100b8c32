#pragma once
// Shared by every C++ test area: expect a std::invalid_argument whose message
// names what it should (field, value or rule).

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace quadrobust::testing {

/// Calls f and expects std::invalid_argument with `needle` in its message.
template <typename F>
void expect_invalid(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no std::invalid_argument; expected a message containing '" << needle << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "message '" << e.what() << "' lacks '" << needle << "'";
  }
}

}  // namespace quadrobust::testing

/// Statement form of expect_invalid; gtest's failure line points at the statement.
#define EXPECT_INVALID(stmt, needle) ::quadrobust::testing::expect_invalid([&] { stmt; }, needle)
