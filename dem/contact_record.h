#pragma once
// One contact of the force network, as written to output.
#include "dem/vec3.h"

namespace dem {

struct ContactForceRecord {
  Vec3 a, b;  // line ends: the two particle centres, or particle centre and wall contact point
  Vec3 normal_force, tangential_force;  // force on the first body (N)
  int wall = -1;                        // index of the wall, or -1 for a particle pair
};

}  // namespace dem
