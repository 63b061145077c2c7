// libFuzzer target: the LAMMPS data file reader (io/data_file.cc), including the overlap
// check. Any input must give particles or a one-line InputError.
#include "dem/errors.h"
#include "io/data_file.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // In memory (parse_lammps_data: the reader of read_lammps_data without the gzip layer).
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const dem::DataFileContents d = dem::parse_lammps_data(text, "fuzz.data", 0);
    if (d.particles.size() != d.particles.n_owned()) __builtin_trap();
  } catch (const dem::InputError& e) {
    gb_fuzz::check_one_line(e.what());
  }
  return 0;
}
