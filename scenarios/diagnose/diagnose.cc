// diagnose: where a simulated direct shear test departs from lab data, which unmodelled
// effect explains it, and how far the gap shrinks once that effect is added; with --blind,
// the check of the diagnosis itself on synthetic lab data with a hidden effect.
//   diagnose file.prm                   diagnose the lab data of the file
//   diagnose file.prm --blind [--require-top1 F] [--require-false-rate F]
//   diagnose file.prm --check-preparation   magnitude 0 of each preparation-stage effect is the baseline
//   diagnose --print-parameters
// The methods live in analysis/diagnosis*.h, the modes and reports in diagnose_app.h and
// diagnose_report.h; this file parses the command line and runs.
#include <deal.II/base/parameter_handler.h>

#include <iostream>

#include "dem/errors.h"
#include "io/parameters.h"
#include "scenarios/common/run_main.h"
#include "scenarios/diagnose/diagnose_app.h"

namespace {
constexpr const char* kUsage =
    "diagnose file.prm [--blind [--require-top1 F] [--require-false-rate F] | --check-preparation] | --print-parameters";
}  // namespace

int main(int argc, char** argv) {
  dealii::ParameterHandler prm;
  diagnose::declare_parameters(prm);
  const auto cl = scenarios::parse_command_line(argc, argv, "diagnose", kUsage, {"--blind", "--check-preparation"}, prm,
                                                {"--require-top1", "--require-false-rate"});
  if (cl.exit_now) return *cl.exit_now;
  if (cl.prm_file.empty()) {
    std::cerr << "diagnose: error: give a parameter file (see scenarios/diagnose/*.prm)\n";
    return dem::kExitBadInput;
  }
  diagnose::BlindLimits limits;
  limits.top1 = cl.number("--require-top1", limits.top1);
  limits.false_rate = cl.number("--require-false-rate", limits.false_rate);
  return scenarios::run_main("diagnose", [&]() -> int {
    dem::read_parameter_file(prm, cl.prm_file);
    diagnose::Inputs in = diagnose::read_inputs(prm, cl.prm_file);
    if (cl.has("--check-preparation")) return diagnose::check_preparation(prm, in);
    return cl.has("--blind") ? diagnose::run_blind(prm, in, limits) : diagnose::run_lab(prm, in);
  });
}
