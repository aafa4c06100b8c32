#pragma once
// Thrown when a simulation leaves the region where its numbers mean anything
// (non-finite state, Euler-angle singularity, ...). It carries when and why so
// a caller can report it; Python sees quadrobust.DivergenceError (a RuntimeError).

#include <stdexcept>
#include <string>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

class DivergenceError : public std::runtime_error {
 public:
  DivergenceError(double time, long step, const std::string& reason)
      : std::runtime_error("simulation diverged at t = " + format_value(time) + " s (step " +
                           std::to_string(step) + "): " + reason),
        time_(time), step_(step), reason_(reason) {}
  double time() const { return time_; }
  long step() const { return step_; }
  const std::string& reason() const { return reason_; }

 private:
  double time_;
  long step_;
  std::string reason_;
};

}  // namespace quadrobust
