// libFuzzer target: the ASCII and binary STL reader (io/stl.cc) and the vertex welding of
// dem/triangle_mesh.cc. Any input must give a mesh or a one-line InputError.
#include "dem/errors.h"
#include "io/stl.h"
#include "tests/fuzz/fuzz_common.h"

#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // In memory (io/stl.h parse_stl is read_stl after the file is read), not through a file.
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    const dem::TriangleMesh m = dem::parse_stl(bytes, "fuzz.stl", 1e-3);
    for (std::size_t t = 0; t < m.n_triangles(); ++t)
      for (int k = 0; k < 3; ++k)
        if (m.triangles[t][k] >= m.vertices.size()) __builtin_trap();
  } catch (const dem::InputError& e) {
    gb_fuzz::check_one_line(e.what());
  }
  return 0;
}
