// libFuzzer target: the .prm reader (io/parameters.cc: include expansion, deal.II's
// ParameterHandler, the error collapsing) and the list parser, on the entries the
// executables declare most often (time, a material, a number list; few entries, since
// declaring them is most of the cost of an execution).
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/patterns.h>

#include "dem/errors.h"
#include "io/parameters.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = gb_fuzz::write_input("prm", ".prm", data, size);
  dealii::ParameterHandler prm;
  dem::TimeParameters::declare_parameters(prm);
  dem::MaterialParameters::declare_parameters(prm, "particle",
                                              dem::Material{"particle", 54.6e9, 0.3, 7780, 0.6, 0.0963, 0.0});
  prm.enter_subsection("Shear");
  prm.declare_entry("profiles at", "0.001, 0.002", dealii::Patterns::Anything(), "list");
  prm.leave_subsection();
  try {
    dem::read_parameter_file(prm, path);
    dem::TimeParameters time;
    time.parse_parameters(prm);
    dem::MaterialParameters::parse_parameters(prm, "particle");
    prm.enter_subsection("Shear");
    const std::string list = prm.get("profiles at");
    prm.leave_subsection();
    dem::parse_number_list(list, "Shear/profiles at", path, "m", 0.0, 10.0);
  } catch (const dem::InputError& e) {
    gb_fuzz::check_one_line(e.what());
  }
  return 0;
}
