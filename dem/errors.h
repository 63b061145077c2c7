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

// Exit status of every executable (docs/user_guide.md): one mapping, used by
// scenarios/common/run_main.h.
enum ExitStatus : int {
  kExitSuccess = 0,
  kExitFailure = 1,           // an unexpected error (a bug, or the system refused something)
  kExitBadInput = 2,          // InputError: bad parameter file, data file, option or checkpoint
  kExitSimulationFailed = 3,  // SimulationError: the run became physically meaningless
  kExitInterrupted = 4,       // stopped by SIGINT / SIGTERM or a stop request, checkpoint written
};

}  // namespace dem
