#include "io/parameters.h"

#include <deal.II/base/exceptions.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/patterns.h>

#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <variant>
#include <vector>

#include "dem/errors.h"
#include "io/number_format.h"

namespace dem {

using dealii::ParameterHandler;
namespace Patterns = dealii::Patterns;

namespace {


// Text of a default value with 12 significant digits (std::to_string prints 0.096300).
std::string fmt(double v) { return format_number(v, 12); }

std::string bool_text(bool b) { return b ? "true" : "false"; }

// The .prm name of a rolling resistance model (Time/rolling resistance).
std::string rolling_name(RollingModel m) {
  return m == RollingModel::constant_torque ? "constant" : (m == RollingModel::epsd ? "epsd" : "none");
}

// The .prm names of the contact models (Time/contact model), from the model table.
std::string contact_model_name(ContactModel m) {
  for (const ContactModelName& c : kContactModels)
    if (c.model == m) return c.name;
  return "";
}
std::string contact_model_selection() {
  std::string s;
  for (const ContactModelName& c : kContactModels) s += (s.empty() ? "" : "|") + std::string(c.name);
  return s;
}

Vec3 parse_vec(const std::string& text, const std::string& entry) {
  std::istringstream s(text);
  Vec3 v;
  char c1 = 0, c2 = 0;
  if (!(s >> v.x >> c1 >> v.y >> c2 >> v.z) || c1 != ',' || c2 != ',')
    throw InputError("entry '" + entry + "' = '" + text + "' is not a vector 'x, y, z'");
  return v;
}

// Collapses a deal.II exception text into one line.
std::string one_line(const std::string& text) {
  std::string s;
  for (const char c : text) {
    const bool space = std::isspace(static_cast<unsigned char>(c));
    if (space && (s.empty() || s.back() == ' ')) continue;
    s += space ? ' ' : c;
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

// A real number in [lo, hi): deal.II's Patterns::Double has inclusive bounds only, and
// Poisson's ratio must stay below 0.5.
class DoubleBelow : public Patterns::PatternBase {
 public:
  DoubleBelow(double lo, double hi) : lo_(lo), hi_(hi) {}
  bool match(const std::string& text) const override {
    std::istringstream in(text);
    double v = 0.0;
    char rest = 0;
    if (!(in >> v) || (in >> rest)) return false;
    return std::isfinite(v) && v >= lo_ && v < hi_;
  }
  std::string description(const OutputStyle = Machine) const override {
    return "[Double " + fmt(lo_) + " <= x < " + fmt(hi_) + "]";
  }
  std::unique_ptr<Patterns::PatternBase> clone() const override {
    return std::make_unique<DoubleBelow>(lo_, hi_);
  }

 private:
  double lo_, hi_;
};

// Where a line of the expanded parameter text came from.
struct SourceLine {
  std::string file;
  int line;
};

std::string directory_of(const std::string& path) {
  return path.find('/') == std::string::npos ? "" : path.substr(0, path.rfind('/') + 1);
}

// The text of a .prm line that deal.II reads: before an unescaped '#', without surrounding
// blanks.
std::string statement(const std::string& line) {
  std::string s;
  for (std::size_t i = 0; i < line.size(); ++i) {
    if (line[i] == '#' && (i == 0 || line[i - 1] != '\\')) break;
    s += line[i];
  }
  const std::size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const std::size_t b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

constexpr int kMaxIncludeDepth = 16;

// Entries that name a file to read. In an included file a relative name is taken from that
// file's folder, as an include is: the line reaches deal.II with the name made absolute. (The
// file given on the command line keeps its relative names; each executable takes them from
// that file's folder.)
bool names_an_input_file(const std::string& entry) {
  static const char* const kEntries[] = {"data file", "mesh file", "stl file", "specimen", "curve file",
                                         "shape file", "lab table",
                                         // diagnose: the baseline and reference models, the effect
                                         // library, the case list, the lab table and curves, the
                                         // result stores.
                                         "baseline", "reference baseline", "effect library", "case list",
                                         "table", "curves", "result store", "reference result store"};
  for (const char* e : kEntries)
    if (entry == e) return true;
  return false;
}

// name taken from dir if it is relative ("a.csv" -> "/dir/a.csv"); empty or absolute as it is.
std::string absolute_file(const std::string& name, const std::string& dir) {
  if (name.empty() || name.front() == '/') return name;
  return std::filesystem::absolute(dir + name).lexically_normal().string();
}

// The same for every item of a comma-separated list ("a.csv, b.csv" -> "/dir/a.csv, /dir/b.csv").
std::string absolute_file_list(const std::string& value, const std::string& dir) {
  std::string out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = value.find(',', start);
    if (start > 0) out += ", ";
    out += absolute_file(statement(value.substr(start, comma == std::string::npos ? std::string::npos : comma - start)), dir);
    if (comma == std::string::npos) return out;
    start = comma + 1;
  }
}

// "set NAME = VALUE" of an included file with a relative VALUE for an entry that names a
// file: the same line with the VALUE taken from dir (the included file's folder).
std::string with_absolute_file(const std::string& st, const std::string& line, const std::string& dir) {
  const std::size_t eq = st.find('=');
  if (eq == std::string::npos) return line;
  const std::string name = statement(st.substr(4, eq - 4));
  const std::string value = statement(st.substr(eq + 1));
  if (!names_an_input_file(name) || value.empty()) return line;
  // Lab/curves is a list of files; every other entry names one file (which may hold a comma).
  return "set " + name + " = " + (name == "curves" ? absolute_file_list(value, dir) : absolute_file(value, dir));
}

// Appends the lines of path to text, with "include" lines replaced by the included file's
// lines (a relative name is taken from the including file's folder, at every level; deal.II
// itself would look in the working directory). Counts the 'set' lines.
void expand_includes(const std::string& path, const std::string& included_from, int depth,
                     std::string& text, std::vector<SourceLine>& lines, int& n_set) {
  if (depth > kMaxIncludeDepth)
    throw InputError(included_from + "include nesting deeper than " +
                     std::to_string(kMaxIncludeDepth) + " levels (does a file include itself?)");
  // Only regular files: a device or fifo (/dev/zero, /dev/stdin) would never end.
  std::error_code ec;
  std::ifstream file;
  if (std::filesystem::is_regular_file(path, ec)) file.open(path);
  if (!file.is_open()) {
    if (included_from.empty()) throw InputError(path + ": cannot open parameter file");
    throw InputError(included_from + "cannot open the included file '" + path + "'");
  }
  const std::string dir = directory_of(path);
  std::string line;
  int number = 0;
  while (std::getline(file, line)) {
    ++number;
    // A NUL byte passes deal.II's pattern check and then fails its conversion with an
    // exception of its own: a parameter file is text, so refuse it here, naming the line.
    if (line.find('\0') != std::string::npos)
      throw InputError(path + ": line " + std::to_string(number) +
                       ": a NUL byte: a parameter file must be text (is this a binary file?)");
    const std::string st = statement(line);
    // deal.II reads a value holding '{' as a MultipleParameterLoop variant and skips its
    // pattern check, so that a malformed number would fail only at its conversion, with an
    // exception of its own (found by fuzz_prm): braces are not part of this syntax.
    if (st.find('{') != std::string::npos)
      throw InputError(path + ": line " + std::to_string(number) +
                       ": '{' in a value: braces are not part of the parameter syntax (a "
                       "list is written 'a, b, c')");
    if (st.compare(0, 8, "include ") == 0 || st.compare(0, 8, "INCLUDE ") == 0) {
      std::string name = statement(st.substr(8));
      const std::string from = path + ": line " + std::to_string(number) + ": ";
      if (name.empty()) throw InputError(from + "'include' names no file");
      if (name.front() != '/') name = dir + name;
      expand_includes(name, from, depth + 1, text, lines, n_set);
      continue;
    }
    const bool set = st.compare(0, 4, "set ") == 0 || st.compare(0, 4, "SET ") == 0;
    n_set += set;
    text += set && depth > 0 ? with_absolute_file(st, line, dir) : line;
    text += '\n';
    lines.push_back({path, number});
  }
  if (file.bad()) throw InputError(path + ": error while reading the parameter file");
}

// deal.II names a line of the expanded text "Line <n> of file <top>": name the file and line
// it came from instead.
std::string map_line_references(const std::string& msg, const std::string& top,
                                const std::vector<SourceLine>& lines) {
  const std::string head = "Line <", mid = "> of file <" + top + ">";
  std::string out;
  std::size_t pos = 0;
  for (;;) {
    const std::size_t a = msg.find(head, pos);
    if (a == std::string::npos) break;
    const std::size_t digits = a + head.size();
    int n = 0;
    const auto r = std::from_chars(msg.data() + digits, msg.data() + msg.size(), n);
    if (r.ec != std::errc() || msg.compare(r.ptr - msg.data(), mid.size(), mid) != 0) {
      out += msg.substr(pos, digits - pos);
      pos = digits;
      continue;
    }
    out += msg.substr(pos, a - pos);
    if (n >= 1 && static_cast<std::size_t>(n) <= lines.size())
      out += "Line <" + std::to_string(lines[n - 1].line) + "> of file <" + lines[n - 1].file + ">";
    else
      out += msg.substr(a, (r.ptr - msg.data()) + mid.size() - a);
    pos = (r.ptr - msg.data()) + mid.size();
  }
  return out + msg.substr(pos);
}

}  // namespace

std::vector<double> parse_number_list(const std::string& text, const std::string& entry,
                                      const std::string& file, const std::string& unit,
                                      double lo, double hi) {
  const std::string where = (file.empty() ? std::string("defaults") : file) + ": " + entry +
                            " = '" + text + "': ";
  std::vector<double> v;
  std::size_t start = 0, item = 0;
  for (;;) {
    const std::size_t comma = text.find(',', start);
    const std::string field = statement(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    ++item;
    if (field.empty()) {
      if (comma != std::string::npos || item > 1)
        throw InputError(where + "item " + std::to_string(item) +
                         " is empty (a list of numbers separated by commas)");
    } else {
      const char* first = field.data();
      const char* last = first + field.size();
      if (*first == '+') ++first;
      double x = 0.0;
      const auto r = std::from_chars(first, last, x);
      if (r.ec != std::errc() || r.ptr != last || !std::isfinite(x))
        throw InputError(where + "item " + std::to_string(item) + " '" + field +
                         "' is not a number" +
                         (r.ec == std::errc() && r.ptr != first
                              ? " (no unit suffix: the value is in " + unit + ")"
                              : " (a list of numbers in " + unit + " separated by commas)"));
      if (!(x >= lo && x <= hi))
        throw InputError(where + "item " + std::to_string(item) + " = " + fmt(x) + " " + unit +
                         " is outside the allowed range [" + fmt(lo) + ", " + fmt(hi) + "] " +
                         unit);
      v.push_back(x);
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return v;
}

void TimeParameters::declare_parameters(ParameterHandler& prm) {
  const TimeParameters d;  // the defaults are the struct's
  prm.enter_subsection("Time");
  prm.declare_entry("time step", fmt(d.time_step), Patterns::Double(0.0, 1.0),
                    "Time step (s). 0 selects 'safety factor' x the Rayleigh time step; a "
                    "value above the Rayleigh step is refused.");
  prm.declare_entry("safety factor", fmt(d.safety_factor), Patterns::Double(1e-6, 1.0),
                    "Fraction of the Rayleigh time step used when 'time step' is 0 (-).");
  prm.declare_entry("end time", fmt(d.end_time), Patterns::Double(0.0, 1e6), "Simulated time (s).");
  prm.declare_entry("gravity", fmt(d.gravity.x) + ", " + fmt(d.gravity.y) + ", " + fmt(d.gravity.z),
                    Patterns::List(Patterns::Double(), 3, 3, ","),
                    "Gravitational acceleration vector (m/s2).");
  prm.declare_entry("neighbour skin", fmt(d.skin), Patterns::Double(0.0, 1.0),
                    "Verlet list skin (m). 0 selects 0.3 x the largest particle radius.");
  prm.declare_entry("sort interval", std::to_string(d.sort_interval), Patterns::Integer(0, 100000000),
                    "Steps between re-sorts of particles by cell (0: never).");
  prm.declare_entry("rolling resistance", rolling_name(d.contact.rolling), Patterns::Selection("none|constant|epsd"),
                    "Rolling resistance model: none, constant torque (Ai et al. 2011 model A) "
                    "or elastic-plastic spring (EPSD, model C).");
  prm.declare_entry("contact model", contact_model_name(d.contact.model),
                    Patterns::Selection(contact_model_selection()),
                    "Contact law: hertz-mindlin (Hertz normal, Mindlin tangential with history) "
                    "or linear (spring-dashpot: the normal stiffness below, k_t = stiffness ratio "
                    "x k_n, damping from each pair's restitution, the same Coulomb sliding and "
                    "tangential history). With linear, direct_shear's automatic step is a fraction "
                    "(safety factor) of t_c / 10, t_c = pi sqrt(m*/k) of the lightest pair; settle "
                    "keeps the Rayleigh step: set its time step by hand.");
  prm.declare_entry("linear normal stiffness", fmt(d.contact.normal_stiffness), Patterns::Double(1e-3, 1e15),
                    "Normal spring stiffness k_n of the linear contact model (N/m); not used by "
                    "hertz-mindlin.");
  prm.declare_entry("linear stiffness ratio", format_number(d.contact.stiffness_ratio, 17), Patterns::Double(0.0, 10.0),
                    "Tangential over normal stiffness k_t / k_n of the linear contact model (-); "
                    "2/7 gives a solid sphere equal normal and tangential periods.");
  prm.leave_subsection();
}

void TimeParameters::parse_parameters(ParameterHandler& prm) {
  prm.enter_subsection("Time");
  time_step = prm.get_double("time step");
  safety_factor = prm.get_double("safety factor");
  end_time = prm.get_double("end time");
  gravity = parse_vec(prm.get("gravity"), "Time/gravity");
  skin = prm.get_double("neighbour skin");
  sort_interval = prm.get_integer("sort interval");
  const std::string r = prm.get("rolling resistance");
  for (const RollingModel m : {RollingModel::none, RollingModel::constant_torque, RollingModel::epsd})
    if (r == rolling_name(m)) contact.rolling = m;
  const std::string model = prm.get("contact model");
  for (const ContactModelName& c : kContactModels)
    if (model == c.name) contact.model = c.model;
  contact.normal_stiffness = prm.get_double("linear normal stiffness");
  contact.stiffness_ratio = prm.get_double("linear stiffness ratio");
  prm.leave_subsection();
}

namespace {
// The entries of a "Material <name>" subsection: each declared with the given material's
// value as its default and parsed into the same member.
struct MaterialEntry {
  const char* name;
  double Material::*member;
  std::shared_ptr<const Patterns::PatternBase> pattern;
  const char* doc;
};

const std::vector<MaterialEntry>& material_entries() {
  static const std::vector<MaterialEntry> entries = {
      {"Young's modulus", &Material::youngs_modulus, std::make_shared<Patterns::Double>(1e3, 1e13),
       "Young's modulus E (Pa)."},
      {"Poisson's ratio", &Material::poisson_ratio, std::make_shared<DoubleBelow>(-0.99, 0.5),
       "Poisson's ratio nu (-), below 0.5."},
      {"density", &Material::density, std::make_shared<Patterns::Double>(0.0, 1e5),
       "Density (kg/m3); ignored for walls."},
      {"restitution", &Material::restitution, std::make_shared<Patterns::Double>(0.01, 1.0),
       "Coefficient of restitution e (-); pairs mix by harmonic mean."},
      {"friction", &Material::friction, std::make_shared<Patterns::Double>(0.0, 10.0),
       "Sliding friction coefficient mu (tangent, -); pairs mix by harmonic mean, "
       "except in direct_shear, where the box and plate values are the "
       "particle-wall interface coefficients themselves."},
      {"rolling friction", &Material::rolling_friction, std::make_shared<Patterns::Double>(0.0, 10.0),
       "Rolling resistance coefficient mu_r (-), used when a rolling model is on."},
  };
  return entries;
}
}  // namespace

void MaterialParameters::declare_parameters(ParameterHandler& prm, const std::string& name,
                                            const Material& d) {
  prm.enter_subsection("Material " + name);
  for (const MaterialEntry& e : material_entries()) prm.declare_entry(e.name, fmt(d.*e.member), *e.pattern, e.doc);
  prm.leave_subsection();
}

Material MaterialParameters::parse_parameters(ParameterHandler& prm, const std::string& name) {
  Material m;
  m.name = name;
  prm.enter_subsection("Material " + name);
  for (const MaterialEntry& e : material_entries()) m.*e.member = prm.get_double(e.name);
  prm.leave_subsection();
  return m;
}

namespace {
// The entries of the Output subsection: each declared with the struct's default and parsed
// into the same member.
struct OutputEntry {
  const char* name;
  std::variant<std::string OutputParameters::*, bool OutputParameters::*, double OutputParameters::*> member;
  std::shared_ptr<const Patterns::PatternBase> pattern;
  const char* doc;
};

const std::vector<OutputEntry>& output_entries() {
  using O = OutputParameters;
  const auto boolean = std::make_shared<Patterns::Bool>();
  const auto seconds = std::make_shared<Patterns::Double>(0.0, 1e6);
  static const std::vector<OutputEntry> entries = {
      {"folder", &O::folder, std::make_shared<Patterns::Anything>(), "Output folder (created if missing)."},
      {"overwrite", &O::overwrite, boolean, "Allow writing into a non-empty output folder."},
      {"vtk interval", &O::vtk_interval, seconds,
       "Simulated time between VTK frames (s); 0 writes only the last frame."},
      {"csv interval", &O::csv_interval, seconds, "Simulated time between CSV rows (s); 0 writes every step."},
      {"write contacts", &O::write_contacts, boolean, "Write the contact force network (.vtp) with each VTK frame."},
      {"contacts above mean only", &O::contacts_above_mean_only, boolean,
       "Keep only contacts whose normal force exceeds the mean."},
      {"progress interval", &O::progress_interval, seconds, "Wall-clock seconds between progress lines (0: none)."},
  };
  return entries;
}
}  // namespace

void OutputParameters::declare_parameters(ParameterHandler& prm) {
  const OutputParameters d;  // the defaults are the struct's
  prm.enter_subsection("Output");
  for (const OutputEntry& e : output_entries()) {
    std::string text;
    if (const auto* m = std::get_if<std::string OutputParameters::*>(&e.member)) text = d.**m;
    if (const auto* m = std::get_if<bool OutputParameters::*>(&e.member)) text = bool_text(d.**m);
    if (const auto* m = std::get_if<double OutputParameters::*>(&e.member)) text = fmt(d.**m);
    prm.declare_entry(e.name, text, *e.pattern, e.doc);
  }
  prm.leave_subsection();
}

void OutputParameters::parse_parameters(ParameterHandler& prm) {
  prm.enter_subsection("Output");
  for (const OutputEntry& e : output_entries()) {
    if (const auto* m = std::get_if<std::string OutputParameters::*>(&e.member)) this->**m = prm.get(e.name);
    if (const auto* m = std::get_if<bool OutputParameters::*>(&e.member)) this->**m = prm.get_bool(e.name);
    if (const auto* m = std::get_if<double OutputParameters::*>(&e.member)) this->**m = prm.get_double(e.name);
  }
  prm.leave_subsection();
}

void read_parameter_file(ParameterHandler& prm, const std::string& path) {
  // Included files are read here, line by line, so that a relative name is resolved against
  // the including file at every level; error messages name the file and line of origin.
  std::string text;
  std::vector<SourceLine> lines;
  int n_set = 0;
  expand_includes(path, "", 0, text, lines, n_set);
  if (n_set == 0)
    throw InputError(path + ": the parameter file sets no entry (it is empty or holds only "
                     "comments and subsection lines); refusing to run on the built-in defaults "
                     "(give at least Output/folder; --print-parameters lists every entry)");
  std::istringstream in(text);
  try {
    prm.parse_input(in, path, "", false);
  } catch (const dealii::ExceptionBase& e) {
    std::ostringstream info;
    e.print_info(info);
    std::string msg = map_line_references(one_line(info.str()), path, lines);
    if (msg.find(path) == std::string::npos &&
        (lines.empty() || msg.find(lines.front().file) == std::string::npos))
      msg = path + ": " + msg;
    throw InputError(msg);
  }
}

void print_parameter_reference(const ParameterHandler& prm, std::ostream& out) {
  prm.print_parameters(out, ParameterHandler::OutputStyle::PRM);
}

void write_resolved_parameters(const ParameterHandler& prm, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw InputError(path + ": cannot write the resolved parameters");
    prm.print_parameters(out, ParameterHandler::OutputStyle::ShortPRM);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw InputError(path + ": cannot write the resolved parameters");
}

}  // namespace dem
