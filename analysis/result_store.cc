#include "analysis/result_store.h"

#include <zlib.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "analysis/csv_fields.h"
#include "analysis/shear_curve.h"  // InputError

namespace analysis {
namespace fs = std::filesystem;

namespace {

constexpr const char* kMagic = "# diagnosis result store";

struct GzClose {
  void operator()(gzFile_s* f) const { gzclose(f); }
};

// The whole file (gzip or plain), uncompressed.
std::string read_all(const std::string& path) {
  std::unique_ptr<gzFile_s, GzClose> f(gzopen(path.c_str(), "rb"));
  if (!f) throw InputError(path + ": cannot open the result store");
  std::string out;
  char buf[65536];
  int n;
  while ((n = gzread(f.get(), buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(n));
  int err = Z_OK;
  const char* msg = gzerror(f.get(), &err);
  if (n < 0 || (err != Z_OK && err != Z_STREAM_END))
    throw InputError(path + ": read error in the result store: " + std::string(msg ? msg : "unknown"));
  return out;
}

}  // namespace

const std::vector<std::string>& stored_columns() {
  static const std::vector<std::string> c = {"shear_displacement_mm", "shear_stress_kPa", "vertical_displacement_mm",
                                             "normal_stress_kPa",     "void_ratio",       "cap_tilt_y_rad"};
  return c;
}

std::string keep_stored_columns(const std::string& csv, const std::string& where) {
  std::istringstream in(csv);
  std::string line;
  std::vector<std::size_t> keep;
  std::ostringstream out;
  std::size_t line_no = 0;
  bool header = false;
  std::vector<std::string_view> fields;
  while (std::getline(in, line)) {
    ++line_no;
    if (!csv::data_fields(line, line_no, fields)) continue;
    if (!header) {
      for (const auto& name : stored_columns()) {
        const std::size_t c = csv::column_index(fields, name);
        if (c != std::string::npos) keep.push_back(c);
      }
      if (csv::column_index(fields, stored_columns().front()) == std::string::npos)
        throw InputError(where + ": no column '" + stored_columns().front() + "' in the header");
      header = true;
    } else if (fields.size() <= *std::max_element(keep.begin(), keep.end())) {
      throw InputError(where + ": line " + std::to_string(line_no) + " has too few fields");
    }
    for (std::size_t i = 0; i < keep.size(); ++i) out << (i ? "," : "") << fields[keep[i]];
    out << "\n";
  }
  if (!header) throw InputError(where + ": no header line");
  return out.str();
}

bool ResultStore::add_file(const std::string& key, const std::string& shear_csv, const std::string& baseline,
                           const std::string& parameters) {
  if (has(key)) return false;
  std::ifstream in(shear_csv, std::ios::binary);
  if (!in) throw InputError(shear_csv + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  runs_.emplace(key, Run{baseline, parameters, keep_stored_columns(s.str(), shear_csv)});
  return true;
}

void ResultStore::read(const std::string& path) {
  const std::string all = read_all(path);
  std::istringstream in(all);
  std::string line, key;
  Run body;
  std::size_t line_no = 0;
  bool inside = false;
  if (all.rfind(kMagic, 0) != 0)
    throw InputError(path + ": not a result store (its first line is not '" + std::string(kMagic) + " ...')");
  while (std::getline(in, line)) {
    ++line_no;
    if (!inside) {
      if (line.empty() || line[0] == '#') continue;
      if (line.rfind("run ", 0) != 0 || line.size() != 4 + 16)
        throw InputError(path + ": line " + std::to_string(line_no) + ": expected 'run <16 hex digits>', got '" + line + "'");
      key = line.substr(4), body = Run{}, inside = true;
    } else if (line == "end") {
      if (body.csv.empty()) throw InputError(path + ": line " + std::to_string(line_no) + ": run " + key + " holds no rows");
      runs_[key] = body;
      inside = false;
    } else if (line.rfind("baseline ", 0) == 0 && body.csv.empty()) {
      body.baseline = line.substr(9);
    } else if (line.rfind("prm ", 0) == 0 && body.csv.empty()) {
      body.parameters += line.substr(4) + "\n";
    } else {
      body.csv += line + "\n";
    }
  }
  if (inside) throw InputError(path + ": run " + key + " has no 'end' line (a truncated store)");
}

void ResultStore::write(const std::string& path, const std::string& note) const {
  ResultStore all;
  if (fs::exists(path)) all.read(path);  // merge: never drop a stored run
  for (const auto& [k, v] : runs_) all.runs_[k] = v;
  const std::string tmp = path + ".tmp";
  {
    std::unique_ptr<gzFile_s, GzClose> f(gzopen(tmp.c_str(), "wb9"));
    if (!f) throw InputError(tmp + ": cannot write the result store");
    std::ostringstream s;
    s << kMagic << ": the shear records of " << all.runs_.size()
      << " diagnosis simulations, keyed by their cache key (docs/diagnosis.md, \"Result store\")\n";
    std::istringstream n(note);
    for (std::string l; std::getline(n, l);) s << "# " << l << "\n";
    for (const auto& [k, v] : all.runs_) {
      s << "run " << k << "\n";
      if (!v.baseline.empty()) s << "baseline " << v.baseline << "\n";
      std::istringstream p(v.parameters);
      for (std::string l; std::getline(p, l);) s << "prm " << l << "\n";
      s << v.csv << "end\n";
    }
    const std::string text = s.str();
    if (gzwrite(f.get(), text.data(), static_cast<unsigned>(text.size())) != static_cast<int>(text.size()))
      throw InputError(tmp + ": write error in the result store");
    if (gzclose(f.release()) != Z_OK) throw InputError(tmp + ": write error in the result store");
  }
  fs::rename(tmp, path);
}

}  // namespace analysis
