#pragma once
// The one exception-to-exit-status mapping of the executables (dem::ExitStatus,
// docs/user_guide.md): every main runs its body through run_main.
#include <exception>
#include <iostream>
#include <stdexcept>

#include "dem/errors.h"

namespace scenarios {

// Runs body() (which returns an exit status) and maps what it throws to a one-line message
// on stderr, prefixed by the program name, and an exit status.
template <class Body>
int run_main(const char* program, Body&& body) {
  try {
    return body();
  } catch (const dem::InputError& e) {
    std::cerr << program << ": error: " << e.what() << std::endl;
    return dem::kExitBadInput;
  } catch (const std::invalid_argument& e) {  // argument checks of library constructors
    std::cerr << program << ": error: " << e.what() << std::endl;
    return dem::kExitBadInput;
  } catch (const dem::SimulationError& e) {
    std::cerr << program << ": simulation failed: " << e.what() << std::endl;
    return dem::kExitSimulationFailed;
  } catch (const std::exception& e) {
    std::cerr << program << ": error: " << e.what() << std::endl;
    return dem::kExitFailure;
  }
}

}  // namespace scenarios
