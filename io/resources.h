#pragma once
// Where an executable finds the project's resources (lab tables, material cards, plot
// scripts, sibling executables), so that it works both in the build tree and installed.
#include <string>

namespace dem {

// Folder of the running executable (from /proc/self/exe); empty if it cannot be read.
std::string executable_folder();

// The resource folder, the first that exists of:
//   $GB_DATA_DIR (if set),
//   <executable folder>/../share/granular-boundaries (an installed tree),
//   the source tree the executable was built from.
// `relative` (e.g. "data/lab_tables.csv") is appended. Throws InputError naming every
// folder tried when the resource is in none of them.
std::string resource_path(const std::string& relative);

// A sibling executable: <executable folder>/<name> if it exists (installed), else
// `build_tree_path` (its location in the build tree).
std::string sibling_executable(const std::string& name, const std::string& build_tree_path);

}  // namespace dem
