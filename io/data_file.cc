#include "io/data_file.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "dem/constants.h"
#include "dem/errors.h"
#include "io/checkpoint.h"

namespace dem {

namespace {

struct GzClose {
  void operator()(gzFile_s* f) const { gzclose(f); }
};

// Line reader over gzip or plain text files.
class LineReader {
 public:
  explicit LineReader(const std::string& path) : path_(path), file_(gzopen(path.c_str(), "rb")) {
    if (!file_) throw InputError(path + ": cannot open data file");
  }
  // Lines of a text in memory (not compressed); path names it in messages.
  LineReader(const std::string& path, const std::string& text) : path_(path), text_(&text) {}

  // Reads the next line without its line ending; false at end of file.
  bool next(std::string& line) {
    line.clear();
    if (text_) {
      if (pos_ >= text_->size()) return false;
      const std::size_t end = std::min(text_->find('\n', pos_), text_->size());
      line.assign(*text_, pos_, end - pos_);
      pos_ = end + 1;
      while (!line.empty() && line.back() == '\r') line.pop_back();
      ++line_no_;
      return true;
    }
    std::array<char, 4096> buf;
    bool got = false;
    while (gzgets(file_.get(), buf.data(), static_cast<int>(buf.size())) != nullptr) {
      got = true;
      line.append(buf.data());
      if (!line.empty() && line.back() == '\n') break;
    }
    if (line.empty() || line.back() != '\n') {
      // End of file or a read error (e.g. a truncated gzip stream).
      int err = Z_OK;
      const char* msg = gzerror(file_.get(), &err);
      if (err != Z_OK && err != Z_STREAM_END) {
        std::string what = err == Z_ERRNO ? std::string("I/O error") : std::string(msg);
        if (what.rfind(path_ + ": ", 0) == 0) what.erase(0, path_.size() + 2);  // zlib's prefix
        throw InputError(path_ + ": read error after line " + std::to_string(line_no_) + ": " +
                         what);
      }
    }
    if (!got) return false;
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    ++line_no_;
    return true;
  }

  int line_no() const { return line_no_; }

 private:
  std::string path_;
  std::unique_ptr<gzFile_s, GzClose> file_;
  const std::string* text_ = nullptr;
  std::size_t pos_ = 0;
  int line_no_ = 0;
};

std::vector<std::string_view> split(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
    const std::size_t start = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t' && s[i] != '\r') ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

// Text before a '#' comment, without surrounding blanks.
std::string_view strip(std::string_view s) {
  const std::size_t hash = s.find('#');
  if (hash != std::string_view::npos) s = s.substr(0, hash);
  const std::size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const std::size_t e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

bool parse(std::string_view t, double& v) {
  const char* first = t.data();
  const char* last = first + t.size();
  if (first != last && *first == '+') ++first;
  const auto r = std::from_chars(first, last, v);
  return r.ec == std::errc() && r.ptr == last && std::isfinite(v);
}

bool parse(std::string_view t, std::int64_t& v) {
  const char* first = t.data();
  const char* last = first + t.size();
  if (first != last && *first == '+') ++first;
  const auto r = std::from_chars(first, last, v);
  return r.ec == std::errc() && r.ptr == last;
}

bool looks_numeric(std::string_view t) {
  if (t.empty()) return false;
  const char c = t[0];
  return (c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.';
}

// Sections of other atom styles and force fields, '|'-separated; their lines are skipped.
constexpr std::string_view kOtherSections =
    "|Masses|Ellipsoids|Lines|Triangles|Bodies|Bonds|Angles|Dihedrals|Impropers|Pair Coeffs"
    "|PairIJ Coeffs|Bond Coeffs|Angle Coeffs|Dihedral Coeffs|Improper Coeffs|BondBond Coeffs"
    "|BondAngle Coeffs|MiddleBondTorsion Coeffs|EndBondTorsion Coeffs|AngleTorsion Coeffs"
    "|AngleAngleTorsion Coeffs|AngleAngle Coeffs|";

bool is_other_section(std::string_view name) {
  if (name.find('|') != std::string_view::npos) return false;
  const std::size_t pos = kOtherSections.find(name);
  return pos != std::string_view::npos && kOtherSections[pos - 1] == '|' &&
         kOtherSections[pos + name.size()] == '|';
}

std::string quote(std::string_view t) {
  std::string s(t.substr(0, 60));
  if (t.size() > 60) s += "...";
  return "'" + s + "'";
}

struct PendingVelocity {
  std::int64_t id;
  Vec3 v, w;
  int line;
};

enum class Section { kHeader, kAtoms, kVelocities, kOther };

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

struct Cell {
  std::int64_t i, j, k;
  bool operator==(const Cell& o) const { return i == o.i && j == o.j && k == o.k; }
};
struct CellHash {
  std::size_t operator()(const Cell& c) const {
    std::uint64_t h = static_cast<std::uint64_t>(c.i) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<std::uint64_t>(c.j) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(c.k) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h ^ (h >> 31));
  }
};

// Refuses coinciding spheres (their contact normal is undefined) and overlaps above
// max_fraction of the smaller radius; cells of the largest diameter, each pair once.
void check_overlaps(const std::string& path, const ParticleData& p, const std::vector<int>& line_of,
                    double max_fraction) {
  const std::size_t n = p.size();
  if (n < 2) return;
  double r_max = 0.0;
  for (std::size_t i = 0; i < n; ++i) r_max = std::max(r_max, p.radius[i]);
  const double cell = 2.0 * r_max;
  std::unordered_map<Cell, std::vector<std::uint32_t>, CellHash> grid;
  grid.reserve(n);
  auto cell_of = [&](std::size_t i) {
    return Cell{static_cast<std::int64_t>(std::floor(p.x[i] / cell)),
                static_cast<std::int64_t>(std::floor(p.y[i] / cell)),
                static_cast<std::int64_t>(std::floor(p.z[i] / cell))};
  };
  for (std::size_t i = 0; i < n; ++i) grid[cell_of(i)].push_back(static_cast<std::uint32_t>(i));
  auto atom = [&](std::size_t i) {
    return "atom " + std::to_string(p.id[i]) + " (line " + std::to_string(line_of[i]) + ")";
  };
  for (std::size_t i = 0; i < n; ++i) {
    const Cell c = cell_of(i);
    for (std::int64_t di = -1; di <= 1; ++di)
      for (std::int64_t dj = -1; dj <= 1; ++dj)
        for (std::int64_t dk = -1; dk <= 1; ++dk) {
          const auto it = grid.find({c.i + di, c.j + dj, c.k + dk});
          if (it == grid.end()) continue;
          for (const std::uint32_t j : it->second) {
            if (j <= i) continue;
            const double dx = p.x[j] - p.x[i], dy = p.y[j] - p.y[i], dz = p.z[j] - p.z[i];
            const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
            const double r_small = std::min(p.radius[i], p.radius[j]);
            const double overlap = p.radius[i] + p.radius[j] - d;  // delta = r_i + r_j - |x_i - x_j|
            if (d <= 1e-9 * r_small)
              throw InputError(path + ": " + atom(i) + " and " + atom(j) +
                               " coincide (centre distance " + fmt(d) +
                               " m): the contact normal is undefined");
            if (overlap > max_fraction * r_small)
              throw InputError(path + ": " + atom(i) + " and " + atom(j) + " overlap by " +
                               fmt(overlap) + " m = " + fmt(100.0 * overlap / r_small) +
                               " % of the smaller radius; allowed: up to " +
                               fmt(100.0 * max_fraction) +
                               " % (raise the allowed overlap fraction for soft grains)");
          }
        }
  }
}

}  // namespace

namespace {

DataFileContents read_data(LineReader& reader, const std::string& path, int material_of_type1,
                           double max_overlap_fraction) {
  DataFileContents out;
  auto at = [&](int line) { return path + ": line " + std::to_string(line) + ": "; };

  std::string raw;
  if (!reader.next(raw)) throw InputError(path + ": data file is empty");  // title line

  std::int64_t n_atoms = -1;
  Section section = Section::kHeader;
  int atoms_section_line = 0;
  bool seen_velocities = false;
  std::int64_t atom_lines = 0;
  std::unordered_map<std::int64_t, int> line_of_id;  // id -> line of its Atoms entry
  std::vector<PendingVelocity> velocities;
  std::vector<int> atom_line;  // line of each particle's Atoms entry

  static constexpr const char* kAtomFields[] = {"id", "type", "diameter", "density", "x",
                                                "y",  "z",    "ix",       "iy",      "iz"};

  while (reader.next(raw)) {
    const int line = reader.line_no();
    const std::string_view text = strip(raw);
    if (text.empty()) continue;
    const auto f = split(text);

    if (!looks_numeric(f[0])) {
      // A section keyword.
      if (text == "Atoms") {
        if (atoms_section_line != 0) throw InputError(at(line) + "second Atoms section");
        if (n_atoms < 0)
          throw InputError(at(line) + "Atoms section reached but the header has no 'atoms' count");
        atoms_section_line = line;
        section = Section::kAtoms;
        // The count is only a hint: a huge one must not allocate before any line is read.
        const auto expected = static_cast<std::size_t>(std::min<std::int64_t>(n_atoms, 1 << 12));
        out.particles.reserve(expected);
        line_of_id.reserve(expected);
      } else if (text == "Velocities") {
        if (seen_velocities) throw InputError(at(line) + "second Velocities section");
        seen_velocities = true;
        section = Section::kVelocities;
      } else if (is_other_section(text)) {
        section = Section::kOther;
      } else {
        throw InputError(at(line) + "unexpected line " + quote(text) +
                         " (neither numbers nor a known section name)");
      }
      continue;
    }

    switch (section) {
      case Section::kHeader: {
        auto number = [&](std::size_t k) {
          double v = 0.0;
          if (!parse(f[k], v))
            throw InputError(at(line) + "non-numeric value " + quote(f[k]) + " in header");
          return v;
        };
        if (f.size() == 2 && f[1] == "atoms") {
          if (!parse(f[0], n_atoms) || n_atoms < 0)
            throw InputError(at(line) + "invalid atom count " + quote(f[0]));
        } else if (f.size() == 3 && f[1] == "atom" && f[2] == "types") {
          std::int64_t nt = 0;
          if (!parse(f[0], nt) || nt < 1 || nt > 1000000)
            throw InputError(at(line) + "invalid atom type count " + quote(f[0]));
          out.n_atom_types = static_cast<int>(nt);
        } else if (f.size() == 4 && f[2].size() == 3 && f[3].size() == 3 &&
                   f[2].substr(1) == "lo" && f[3].substr(1) == "hi" && f[2][0] == f[3][0] &&
                   (f[2][0] == 'x' || f[2][0] == 'y' || f[2][0] == 'z')) {
          const double lo = number(0), hi = number(1);
          if (!(hi > lo))
            throw InputError(at(line) + std::string(1, f[3][0]) + "hi must exceed " +
                             std::string(1, f[2][0]) + "lo");
          const char axis = f[2][0];
          (axis == 'x' ? out.box_lo.x : axis == 'y' ? out.box_lo.y : out.box_lo.z) = lo;
          (axis == 'x' ? out.box_hi.x : axis == 'y' ? out.box_hi.y : out.box_hi.z) = hi;
        }
        // Other header lines (bonds, tilt factors, extra per-atom counts) do not matter here.
        break;
      }
      case Section::kAtoms: {
        ++atom_lines;
        if (f.size() != 7 && f.size() != 10)
          throw InputError(at(line) + "Atoms line has " + std::to_string(f.size()) +
                           " fields, expected 7 or 10 (id type diameter density x y z "
                           "[ix iy iz])");
        std::int64_t id = 0, type = 0;
        std::array<double, 5> d{};  // diameter density x y z
        auto bad = [&](std::size_t k) {
          return InputError(at(line) + "non-numeric value " + quote(f[k]) + " in field " +
                            std::to_string(k + 1) + " (" + kAtomFields[k] + ") of Atoms line");
        };
        if (!parse(f[0], id)) throw bad(0);
        if (!parse(f[1], type)) throw bad(1);
        for (std::size_t k = 0; k < 5; ++k)
          if (!parse(f[k + 2], d[k])) throw bad(k + 2);
        for (std::size_t k = 7; k < f.size(); ++k) {
          std::int64_t image = 0;
          if (!parse(f[k], image)) throw bad(k);
        }
        if (type < 1 || (out.n_atom_types > 0 && type > out.n_atom_types))
          throw InputError(at(line) + "atom type " + std::to_string(type) + " outside 1.." +
                           std::to_string(out.n_atom_types));
        if (!(d[0] > 0.0))
          throw InputError(at(line) + "non-positive diameter " + std::string(f[2]) + " for atom " +
                           std::to_string(id));
        if (!(d[1] > 0.0))
          throw InputError(at(line) + "non-positive density " + std::string(f[3]) + " for atom " +
                           std::to_string(id));
        if (!(d[0] <= kMaxDataDiameter))
          throw InputError(at(line) + "diameter " + std::string(f[2]) + " m of atom " +
                           std::to_string(id) + " is absurd; allowed: (0, " +
                           fmt(kMaxDataDiameter) + "] m");
        for (std::size_t k = 2; k < 5; ++k)
          if (!(std::fabs(d[k]) <= kMaxDataCoordinate))
            throw InputError(at(line) + "coordinate " + kAtomFields[k + 2] + " = " +
                             std::string(f[k + 2]) + " m of atom " + std::to_string(id) +
                             " is absurd; allowed: [-" + fmt(kMaxDataCoordinate) + ", " +
                             fmt(kMaxDataCoordinate) + "] m");
        const auto [it, inserted] = line_of_id.try_emplace(id, line);
        if (!inserted)
          throw InputError(at(line) + "duplicate atom id " + std::to_string(id) +
                           " (first on line " + std::to_string(it->second) + ")");
        out.particles.add(id, {d[2], d[3], d[4]}, 0.5 * d[0], d[1],
                          static_cast<int>(type - 1) + material_of_type1);
        atom_line.push_back(line);
        break;
      }
      case Section::kVelocities: {
        if (f.size() != 7)
          throw InputError(at(line) + "Velocities line has " + std::to_string(f.size()) +
                           " fields, expected 7 (id vx vy vz wx wy wz)");
        PendingVelocity pv{0, {}, {}, line};
        std::array<double, 6> d{};
        if (!parse(f[0], pv.id))
          throw InputError(at(line) + "non-numeric atom id " + quote(f[0]) + " in Velocities line");
        for (std::size_t k = 0; k < 6; ++k)
          if (!parse(f[k + 1], d[k]))
            throw InputError(at(line) + "non-numeric value " + quote(f[k + 1]) + " in field " +
                             std::to_string(k + 2) + " of Velocities line");
        pv.v = {d[0], d[1], d[2]};
        pv.w = {d[3], d[4], d[5]};
        velocities.push_back(pv);
        break;
      }
      case Section::kOther:
        break;
    }
  }

  if (n_atoms < 0) throw InputError(path + ": header has no 'atoms' count");
  if (atoms_section_line == 0 && n_atoms > 0)
    throw InputError(path + ": header declares " + std::to_string(n_atoms) +
                     " atoms but the file has no Atoms section");
  if (atom_lines != n_atoms)
    throw InputError(path + ": header declares " + std::to_string(n_atoms) +
                     " atoms but the Atoms section holds " + std::to_string(atom_lines) +
                     " lines (section starts on line " + std::to_string(atoms_section_line) + ")");

  check_overlaps(path, out.particles, atom_line, max_overlap_fraction);

  // Velocities are matched by id; atoms without an entry keep zero velocity.
  std::unordered_map<std::int64_t, std::size_t> index_of_id;
  index_of_id.reserve(out.particles.size());
  for (std::size_t i = 0; i < out.particles.size(); ++i) index_of_id[out.particles.id[i]] = i;
  std::unordered_map<std::int64_t, int> velocity_line;
  velocity_line.reserve(velocities.size());
  for (const auto& pv : velocities) {
    const auto it = index_of_id.find(pv.id);
    if (it == index_of_id.end())
      throw InputError(at(pv.line) + "Velocities line for unknown atom id " +
                       std::to_string(pv.id));
    const auto [vt, inserted] = velocity_line.try_emplace(pv.id, pv.line);
    if (!inserted)
      throw InputError(at(pv.line) + "duplicate Velocities entry for atom id " +
                       std::to_string(pv.id) + " (first on line " + std::to_string(vt->second) +
                       ")");
    out.particles.set_velocity(it->second, pv.v);
    out.particles.set_omega(it->second, pv.w);
  }
  return out;
}

void check_fraction(const std::string& path, double max_overlap_fraction) {
  if (!(max_overlap_fraction >= 0.0 && max_overlap_fraction <= 1.0))
    throw InputError(path + ": allowed overlap fraction " + fmt(max_overlap_fraction) +
                     " is outside [0, 1]");
}

}  // namespace

DataFileContents read_lammps_data(const std::string& path, int material_of_type1,
                                  double max_overlap_fraction) {
  check_fraction(path, max_overlap_fraction);
  LineReader reader(path);
  return read_data(reader, path, material_of_type1, max_overlap_fraction);
}

DataFileContents parse_lammps_data(const std::string& text, const std::string& path,
                                   int material_of_type1, double max_overlap_fraction) {
  check_fraction(path, max_overlap_fraction);
  LineReader reader(path, text);
  return read_data(reader, path, material_of_type1, max_overlap_fraction);
}

namespace {

// Sphere mass as ParticleData::add computes it from a density (the same operations in the
// same order, so that a density found here reproduces the mass bit for bit).
double sphere_mass(double density, double r) {
  return density * 4.0 / 3.0 * kPi * r * r * r;
}

// A density that gives back exactly mass m for radius r: the value of mass / volume rounded to
// 12 significant digits (e.g. 7780 rather than 7780.000000000001) if it does, else the nearest
// doubles around mass / volume; mass / volume itself if none does.
double density_for_mass(double m, double r) {
  const double rho = m / (4.0 / 3.0 * kPi * r * r * r);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.12g", rho);
  const double rounded = std::strtod(buf, nullptr);
  if (sphere_mass(rounded, r) == m) return rounded;
  double up = rho, down = rho;
  for (int k = 0; k < 8; ++k) {
    if (sphere_mass(up, r) == m) return up;
    if (sphere_mass(down, r) == m) return down;
    up = std::nextafter(up, std::numeric_limits<double>::infinity());
    down = std::nextafter(down, 0.0);
  }
  return rho;
}

// The shortest decimal that reads back as the same double (std::to_chars).
void put_number(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace

void write_lammps_data(const std::string& path, const ParticleData& p, const Vec3& box_lo,
                       const Vec3& box_hi, const std::string& title, int material_of_type1) {
  std::vector<std::size_t> order;
  order.reserve(p.n_owned());
  for (std::size_t i = 0; i < p.n_owned(); ++i)
    if (!p.fixed[i]) order.push_back(i);
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return p.id[a] < p.id[b]; });
  Vec3 lo = box_lo, hi = box_hi;
  int n_types = 1;
  for (const std::size_t i : order) {
    const double r = p.radius[i];
    lo = {std::min(lo.x, p.x[i] - r), std::min(lo.y, p.y[i] - r), std::min(lo.z, p.z[i] - r)};
    hi = {std::max(hi.x, p.x[i] + r), std::max(hi.y, p.y[i] + r), std::max(hi.z, p.z[i] + r)};
    const int type = p.material[i] - material_of_type1 + 1;
    if (type < 1)
      throw InputError(path + ": particle id " + std::to_string(p.id[i]) + " has material " +
                       std::to_string(p.material[i]) + ", below the material of atom type 1 (" +
                       std::to_string(material_of_type1) + ")");
    n_types = std::max(n_types, type);
  }
  std::string out;
  out.reserve(160 * (order.size() + 10));
  std::string first_line = title;
  std::replace(first_line.begin(), first_line.end(), '\n', ' ');
  out += first_line + "\n\n" + std::to_string(order.size()) + " atoms\n" + std::to_string(n_types) +
         " atom types\n\n";
  const char* axes[] = {"x", "y", "z"};
  const double los[] = {lo.x, lo.y, lo.z}, his[] = {hi.x, hi.y, hi.z};
  for (int a = 0; a < 3; ++a) {
    put_number(out, los[a]);
    out += ' ';
    put_number(out, his[a]);
    out += std::string(" ") + axes[a] + "lo " + axes[a] + "hi\n";
  }
  out += "\nAtoms # sphere\n\n";
  for (const std::size_t i : order) {
    out += std::to_string(p.id[i]) + ' ' + std::to_string(p.material[i] - material_of_type1 + 1);
    for (const double v :
         {2.0 * p.radius[i], density_for_mass(p.mass[i], p.radius[i]), p.x[i], p.y[i], p.z[i]}) {
      out += ' ';
      put_number(out, v);
    }
    out += " 0 0 0\n";
  }
  out += "\nVelocities\n\n";
  for (const std::size_t i : order) {
    out += std::to_string(p.id[i]);
    for (const double v : {p.vx[i], p.vy[i], p.vz[i], p.wx[i], p.wy[i], p.wz[i]}) {
      out += ' ';
      put_number(out, v);
    }
    out += '\n';
  }
  try {
    write_file_atomically(path, out);
  } catch (const InputError& e) {
    throw InputError(std::string("data file ") + e.what());
  }
}

}  // namespace dem
