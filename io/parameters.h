#pragma once
// Parameter structs of the DEM core, read from deal.II ParameterHandler .prm files. Only
// parameters.cc sees deal.II; this header forward-declares ParameterHandler.
#include <string>
#include <vector>

#include "dem/contact_law.h"
#include "dem/material.h"
#include "dem/vec3.h"

namespace dealii {
class ParameterHandler;
}

namespace dem {

struct TimeParameters {
  double time_step = 0.0;      // s; 0 = automatic
  double safety_factor = 0.2;  // fraction of the Rayleigh step used when automatic
  double end_time = 0.5;       // s
  Vec3 gravity{0, 0, -9.81};
  double skin = 0.0;           // m; 0 = 0.3 x largest radius
  int sort_interval = 1000;    // steps
  // The contact law and its parameters (Time/contact model, linear normal stiffness,
  // linear stiffness ratio) and the rolling resistance (Time/rolling resistance).
  ContactOptions contact;

  static void declare_parameters(dealii::ParameterHandler& prm);
  void parse_parameters(dealii::ParameterHandler& prm);
};

// Declares a material subsection "Material <name>" with the given defaults.
struct MaterialParameters {
  static void declare_parameters(dealii::ParameterHandler& prm, const std::string& name,
                                 const Material& defaults);
  static Material parse_parameters(dealii::ParameterHandler& prm, const std::string& name);
};

struct OutputParameters {
  std::string folder = "output";
  bool overwrite = false;
  double vtk_interval = 0.01;   // s of simulated time between VTK frames
  double csv_interval = 0.001;  // s between CSV rows
  bool write_contacts = true;
  bool contacts_above_mean_only = false;
  double progress_interval = 2.0;  // s of wall-clock time between progress lines

  static void declare_parameters(dealii::ParameterHandler& prm);
  void parse_parameters(dealii::ParameterHandler& prm);
};

// Reads a .prm file into prm. Throws InputError with a one-line message naming the file,
// the line and the entry (unknown entry, value out of range, unreadable file, a file that
// sets no entry at all). "include other.prm" with a relative name is taken from the folder of
// the file holding the include line, at every level of nesting; so is a relative file name
// set in an included file (the entries data file, mesh file, stl file, specimen, curve file,
// shape file, lab table), while those of the file given here stay relative to its folder.
void read_parameter_file(dealii::ParameterHandler& prm, const std::string& path);

// Parses a comma-separated list of plain numbers (an empty text is an empty list). Throws
// InputError naming the file, the entry, the item and the allowed range for an item that is
// not a number (unit suffixes such as '0.25mm' included), is empty or lies outside [lo, hi].
std::vector<double> parse_number_list(const std::string& text, const std::string& entry,
                                      const std::string& file, const std::string& unit,
                                      double lo, double hi);
// Writes all parameters with their documentation (the parameter reference).
void print_parameter_reference(const dealii::ParameterHandler& prm, std::ostream& out);
// Writes the resolved parameters, as a .prm, to path.
void write_resolved_parameters(const dealii::ParameterHandler& prm, const std::string& path);

}  // namespace dem
