#pragma once
#include "dem/material.h"
#include "dem/particles.h"

namespace dem {

// Rayleigh time step, the smallest over the owned particles:
//   dt_R = pi R sqrt(rho / G) / (0.1631 nu + 0.8766)   (design.md section 4)
double rayleigh_time_step(const ParticleData& p, const MaterialTable& materials);

// Chooses the time step. requested <= 0 selects safety_factor * dt_R. A requested step
// above dt_R is refused with an InputError that names the entry and both values.
double choose_time_step(double requested, double safety_factor, double dt_rayleigh,
                        const char* entry_name = "time step");

}  // namespace dem
