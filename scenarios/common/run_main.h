#pragma once
// The one exception-to-exit-status mapping of the executables (dem::ExitStatus,
// docs/user_guide.md): every main runs its body through run_main.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "dem/errors.h"
#include "io/parameters.h"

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

// The command line shared by the scenarios: an optional .prm file, the flags a scenario
// allows and the options it allows that take a number (`--option VALUE`). --help prints
// `usage`, --print-parameters the parameter reference; both set exit_now to success. An
// unknown option, an option without its number or a second file sets exit_now to
// kExitBadInput after a one-line error.
struct CommandLine {
  std::string prm_file;
  std::set<std::string> flags;
  std::map<std::string, double> numbers;
  std::optional<int> exit_now;
  bool has(const std::string& flag) const { return flags.count(flag) > 0; }
  double number(const std::string& option, double fallback) const {
    const auto it = numbers.find(option);
    return it == numbers.end() ? fallback : it->second;
  }
};

inline CommandLine parse_command_line(int argc, char** argv, const char* program, const std::string& usage,
                                      const std::vector<std::string>& allowed_flags,
                                      const dealii::ParameterHandler& prm,
                                      const std::vector<std::string>& number_options = {}) {
  CommandLine cl;
  auto listed = [](const std::vector<std::string>& list, const std::string& arg) {
    return std::find(list.begin(), list.end(), arg) != list.end();
  };
  for (int a = 1; a < argc && !cl.exit_now; ++a) {
    const std::string arg = argv[a];
    if (arg == "--print-parameters") {
      dem::print_parameter_reference(prm, std::cout);
      cl.exit_now = dem::kExitSuccess;
    } else if (arg == "--help" || arg == "-h") {
      std::cout << "usage: " << usage << "\n";
      cl.exit_now = dem::kExitSuccess;
    } else if (listed(allowed_flags, arg)) {
      cl.flags.insert(arg);
    } else if (listed(number_options, arg)) {
      const char* text = a + 1 < argc ? argv[++a] : "";
      char* end = nullptr;
      const double v = std::strtod(text, &end);
      if (!*text || *end || !std::isfinite(v)) {
        std::cerr << program << ": error: " << arg << " takes a number, not '" << text << "' (usage: " << usage
                  << ")\n";
        cl.exit_now = dem::kExitBadInput;
      }
      cl.numbers[arg] = v;
    } else if (!arg.empty() && arg[0] == '-') {
      std::cerr << program << ": error: unknown option '" << arg << "' (usage: " << usage << ")\n";
      cl.exit_now = dem::kExitBadInput;
    } else if (!cl.prm_file.empty()) {
      std::cerr << program << ": error: a second parameter file '" << arg << "' after '" << cl.prm_file
                << "' (usage: " << usage << ")\n";
      cl.exit_now = dem::kExitBadInput;
    } else {
      cl.prm_file = arg;
    }
  }
  return cl;
}

}  // namespace scenarios
