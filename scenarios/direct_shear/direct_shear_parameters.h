#pragma once
// The parameter file of direct_shear. Each entry is one row of a table (section, name, the
// struct member it fills, pattern, documentation; direct_shear_parameters.cc) that both
// declares it, with the member's default as the entry's default, and parses it: a new entry
// is a member with its default in its struct and a row in the table.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "io/parameters.h"
#include "lab/compliant_boundary.h"
#include "lab/direct_shear.h"

namespace scenarios {

// Testing points of Checkpoint/stop at step, at steps, kill at step: "N" (step N) or
// "pour+N", "consolidation+N", "shear+N" (N steps into the phase; phase -1: absolute step).
using TestingPoint = std::pair<int, double>;

// Everything a run reads from its parameter file besides the apparatus.
struct RunInputs {
  dem::DirectShearConfig cfg;
  dem::OutputParameters out;
  std::optional<coupling::CompliantSettings> boundary;  // Boundary/model = compliant
  double ckpt_minutes = 10.0;                            // Checkpoint/interval minutes
  // Checkpoint/stop at step, at steps, kill at step as written, and their points.
  std::string stop_text = "0", ckpt_text, kill_text;
  std::vector<TestingPoint> stop_points, ckpt_points, kill_points;
  std::string specimen;                                   // Checkpoint/specimen
  std::vector<double> stresses{50e3, 100e3, 150e3};       // Analysis/normal stresses (Pa)
  std::string lab_table;                                  // Analysis/lab table (empty: shipped)
  std::string prm_file, prm_dir;
  std::string where() const { return prm_file.empty() ? std::string("defaults") : prm_file; }
};

// Declares every entry of direct_shear's parameter file.
void declare_direct_shear_parameters(dealii::ParameterHandler& prm);
// Reads prm_file (none: the defaults) into prm and parses it; throws dem::InputError naming
// the file, the entry, the value and what is allowed.
RunInputs read_direct_shear_inputs(dealii::ParameterHandler& prm, const std::string& prm_file);

}  // namespace scenarios
