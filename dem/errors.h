#pragma once
// Errors raised on bad input: the message names the file, the entry or line, and what is allowed.
#include <stdexcept>
#include <string>

namespace dem {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

// Raised when a running simulation becomes physically meaningless (NaN, runaway energy,
// particle lost from the domain).
class SimulationError : public std::runtime_error {
 public:
  explicit SimulationError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace dem
