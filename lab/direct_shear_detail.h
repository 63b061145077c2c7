#pragma once
// Helpers shared by the files of the direct shear procedure (lab/direct_shear*.cc).
#include <sstream>
#include <string>

#include "dem/errors.h"

namespace dem::direct_shear_detail {

constexpr double kMinBoxOverGrain = 5.0;  // smallest box diameter / d_max accepted

inline void require(bool ok, const std::string& what) {
  if (!ok) throw InputError(what);
}

// A number for a message, as an ostream writes it (6 significant digits).
inline std::string num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

}  // namespace dem::direct_shear_detail
