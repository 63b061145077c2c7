#pragma once
// STL files: the ASCII and binary readers and a binary writer for triangle meshes.
#include <string>

#include "dem/triangle_mesh.h"

namespace dem {

// Reads an ASCII or binary STL file (format detected from content). Coordinates are
// multiplied by `scale` (e.g. 1e-3 for files in mm). Throws InputError naming the file and
// the line (ASCII) or triangle (binary) on a missing, malformed or truncated file, a vertex
// coordinate beyond 1e4 m after scaling, or a zero-area triangle (named by its index).
TriangleMesh read_stl(const std::string& path, double scale = 1.0,
                      double weld_tolerance_relative = 1e-9);

// The same on the bytes of an STL file already in memory; `path` names it in messages.
TriangleMesh parse_stl(const std::string& data, const std::string& path, double scale = 1.0,
                       double weld_tolerance_relative = 1e-9);

// Writes a binary STL (used for previews and tests).
void write_stl_binary(const std::string& path, const TriangleMesh& mesh,
                      const std::string& header = "dem triangle mesh");

}  // namespace dem
