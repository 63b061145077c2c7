#pragma once
// Laboratory direct shear results (Kittu, Tables 3.3 to 3.7) read from data/lab_tables.csv,
// and the comparison of a simulated peak with them.
#include <istream>
#include <optional>
#include <string>
#include <vector>

#include "analysis/shear_curve.h"  // InputError

namespace analysis {

// One row of data/lab_tables.csv (see data/README.md). The phi' values are given once per
// boundary group (on the 100 kPa row in the dissertation's tables) and are empty elsewhere.
struct LabRow {
  std::string designation;   // e.g. "N-50-D"; not unique across tables (sand and ball bearings)
  std::string table;         // "3.3" ... "3.7"
  std::string material;      // "sand" (Ottawa sand) or "ball_bearings" (precision steel balls)
  std::string boundary;      // plate type: R1.5, R4.8, T1.5, T4.8, S, W, F, N, V-M, V-P
  double normal_stress_kPa;  // initial vertical stress
  std::string density;       // "D" dense or "L" loose
  double void_ratio_min, void_ratio_max;
  double peak_shear_stress_min_kPa, peak_shear_stress_max_kPa;
  std::optional<double> phi_low_deg, phi_high_deg, phi_high_minus_low_deg, phi_average_deg,
      phi_intermediate_deg;
};

// Reads the lab table CSV (header line with the column names above; columns may come in any
// order, extra columns are ignored). Throws InputError naming the file and the line for a
// missing column, a wrong field count, a non-numeric value, a range with min > max, or an
// empty table.
std::vector<LabRow> read_lab_table(const std::string& path);
// The same from a stream; `path` names it in messages.
std::vector<LabRow> read_lab_table(std::istream& in, const std::string& path);

// First row with the given boundary, normal stress (within 1e-6 kPa), density and material;
// nullptr if none. material "" matches any material; the default picks the ball bearing
// tables (3.6, 3.7), the material the DEM specimens idealise.
const LabRow* find_lab_row(const std::vector<LabRow>& rows, const std::string& boundary,
                           double normal_stress_kPa, const std::string& density = "D",
                           const std::string& material = "ball_bearings");

// One-line verdict, e.g. "peak 22.1 kPa is inside the lab range 20.6-24.1 kPa of N-50-D
// (Table 3.6)" or "peak 19.0 kPa is 1.6 kPa below the lab range ...". The range is inclusive.
// Throws InputError for a non-finite peak.
std::string compare_with_lab(const LabRow& row, double peak_kPa);

}  // namespace analysis
