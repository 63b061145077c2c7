#include "io/resources.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <vector>

#include "dem/errors.h"

#ifndef GB_SOURCE_DIR
#define GB_SOURCE_DIR ""
#endif
#ifndef GB_INSTALL_DATADIR
#define GB_INSTALL_DATADIR "share/granular-boundaries"
#endif

namespace dem {

namespace fs = std::filesystem;

std::string executable_folder() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : exe.parent_path().string();
}

std::string resource_path(const std::string& relative) {
  std::vector<fs::path> roots;
  if (const char* env = std::getenv("GB_DATA_DIR"); env && *env) roots.emplace_back(env);
  if (const std::string exe = executable_folder(); !exe.empty())
    roots.push_back(fs::path(exe) / ".." / GB_INSTALL_DATADIR);
  if (*GB_SOURCE_DIR) roots.emplace_back(GB_SOURCE_DIR);
  std::string tried;
  for (const auto& r : roots) {
    std::error_code ec;
    const fs::path p = r / relative;
    if (fs::exists(p, ec)) return fs::weakly_canonical(p, ec).string();
    tried += (tried.empty() ? "" : ", ") + r.string();
  }
  throw InputError("resource '" + relative + "' not found in " + (tried.empty() ? "any folder" : tried) +
                   " (set GB_DATA_DIR to the folder holding data/ and scripts/)");
}

std::string sibling_executable(const std::string& name, const std::string& build_tree_path) {
  std::error_code ec;
  if (const std::string exe = executable_folder(); !exe.empty()) {
    const fs::path p = fs::path(exe) / name;
    if (fs::exists(p, ec)) return p.string();
  }
  return build_tree_path;
}

}  // namespace dem
