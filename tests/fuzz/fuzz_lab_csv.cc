// libFuzzer target: the lab-data CSV readers of the analysis library (analysis/lab_data.cc,
// analysis/shear_curve.cc): the lab table and a shear curve read from the same bytes.
#include "analysis/lab_data.h"
#include "analysis/shear_curve.h"
#include "tests/fuzz/fuzz_common.h"

#include <sstream>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // In memory: the stream overloads the file readers call after opening the file.
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string path = "fuzz.csv";
  try {
    std::istringstream in(text);
    const auto rows = analysis::read_lab_table(in, path);
    if (!rows.empty()) analysis::find_lab_row(rows, rows.front().boundary, rows.front().normal_stress_kPa);
  } catch (const analysis::InputError& e) {
    gb_fuzz::check_one_line(e.what());
  }
  try {
    std::istringstream in(text);
    const analysis::ShearCurve c = analysis::read_shear_curve_csv(in, path);
    if (c.displacement_mm.size() != c.shear_stress_kPa.size()) __builtin_trap();
  } catch (const analysis::InputError& e) {
    gb_fuzz::check_one_line(e.what());
  }
  try {
    std::istringstream in(text);
    analysis::read_shear_curve_csv(in, path, "displacement_mm", "load_N", "");
  } catch (const analysis::InputError& e) {
    gb_fuzz::check_one_line(e.what());
  }
  return 0;
}
