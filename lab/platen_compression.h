#pragma once
// Virtual uniaxial compression test (Kittu, Ch. 5): one sphere between two flat platens that
// approach it at a constant speed, each moving half of the approach, as the lab's single
// particle compression. Records the load-displacement curve that the Hertz / Greenwood-Tripp
// fit of analysis/characterization.h reads.
#include <cstddef>
#include <vector>

#include "dem/material.h"

namespace dem {

struct PlatenCompressionConfig {
  double radius = 5.99e-3;  // sphere radius (m); Fig. 5.15 specimen 1, d = 11.98 mm
  // Printed gypsum sphere (Ch. 5: nu 0.27, 1600 kg/m3; E of Fig. 5.15 specimen 1).
  Material particle{"particle", 2.4e9, 0.27, 1600.0, 0.5, 0.5, 0.0};
  // Steel platen as assumed in Ch. 5 (E 200 GPa, nu 0.27); the contact uses the E* of both.
  Material platen{"platen", 200e9, 0.27, 7800.0, 0.5, 0.5, 0.0};
  double gap = 1e-5;       // initial clearance between each platen and the sphere (m)
  double approach = 8e-4;  // total platen approach at the end, gaps included (m)
  double speed = 5e-3;     // speed of each platen towards the sphere (m/s)
  double time_step = 0.0;  // (s); 0 selects safety_factor x the Rayleigh step
  double safety_factor = 0.2;
  std::size_t record_every = 20;  // steps between recorded samples

  // Throws InputError naming the setting when a value is out of range.
  void validate() const;
};

struct CompressionSample {
  double approach_m;  // platen approach since the start (sum of both platens' travel)
  double load_N;      // mean of the two platens' normal loads
};

// Runs the test (no gravity, the sphere free) and returns one sample every record_every steps,
// the first at the start and the last at the full approach.
std::vector<CompressionSample> run_platen_compression(const PlatenCompressionConfig& cfg);

}  // namespace dem
