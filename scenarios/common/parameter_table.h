#pragma once
// A parameter file's entries as a table: each row (section, name, the struct member it fills,
// pattern, documentation) both declares its entry, with the member's default in a
// default-constructed struct as the entry's default, and parses it into the member. So a
// default is written once, in its struct.
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/patterns.h>

#include <charconv>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "io/parameters.h"

namespace scenarios::parameter_table {

namespace P = dealii::Patterns;

// What a row fills: a member of one of these types (a list: comma-separated plain numbers).
// std::size_t also holds a std::uint64_t (the same type on the platforms built for).
using Field = std::variant<double*, int*, std::size_t*, std::string*, std::vector<double>*>;
using Pattern = std::shared_ptr<const P::PatternBase>;

template <class S>
struct Entry {
  const char* section;
  const char* name;
  std::function<Field(S&)> field;
  Pattern pattern;
  const char* doc;
  // Lists only: the unit and the range of each item, for dem::parse_number_list's messages.
  const char* unit = "";
  double lo = 0.0, hi = 0.0;
};

template <class S, class T>
std::function<Field(S&)> member(T S::*m) {
  return [m](S& s) -> Field { return &(s.*m); };
}

inline Pattern real(double lo = -P::Double::max_double_value, double hi = P::Double::max_double_value) {
  return std::make_shared<P::Double>(lo, hi);
}
inline Pattern integer(int lo, int hi = P::Integer::max_int_value) { return std::make_shared<P::Integer>(lo, hi); }
inline Pattern text() { return std::make_shared<P::Anything>(); }
inline Pattern selection(const char* choices) { return std::make_shared<P::Selection>(choices); }
inline Pattern list_of(double lo, double hi) { return std::make_shared<P::List>(P::Double(lo, hi), 1, 100, ","); }

// The shortest text that reads back as v.
inline std::string shortest(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

// The entry text of a member's value (its default when declaring).
struct DefaultText {
  std::string operator()(const double* v) const { return shortest(*v); }
  std::string operator()(const int* v) const { return std::to_string(*v); }
  std::string operator()(const std::size_t* v) const { return std::to_string(*v); }
  std::string operator()(const std::string* v) const { return *v; }
  std::string operator()(const std::vector<double>* v) const {
    std::string s;
    for (std::size_t k = 0; k < v->size(); ++k) s += (k ? ", " : "") + shortest((*v)[k]);
    return s;
  }
};

template <class S>
void declare_table(dealii::ParameterHandler& prm, const std::vector<Entry<S>>& table) {
  S defaults;
  for (const Entry<S>& e : table) {
    prm.enter_subsection(e.section);
    prm.declare_entry(e.name, std::visit(DefaultText{}, e.field(defaults)), *e.pattern, e.doc);
    prm.leave_subsection();
  }
}

// Parses every row into s; `file` names the parameter file in the messages of lists.
template <class S>
void parse_table(dealii::ParameterHandler& prm, const std::vector<Entry<S>>& table, S& s, const std::string& file) {
  for (const Entry<S>& e : table) {
    prm.enter_subsection(e.section);
    struct Leave {
      dealii::ParameterHandler& p;
      ~Leave() { p.leave_subsection(); }
    } leave{prm};
    const Field f = e.field(s);
    if (auto* d = std::get_if<double*>(&f)) **d = prm.get_double(e.name);
    else if (auto* i = std::get_if<int*>(&f)) **i = static_cast<int>(prm.get_integer(e.name));
    else if (auto* n = std::get_if<std::size_t*>(&f)) **n = static_cast<std::size_t>(prm.get_integer(e.name));
    else if (auto* t = std::get_if<std::string*>(&f)) **t = prm.get(e.name);
    else
      *std::get<std::vector<double>*>(f) = dem::parse_number_list(
          prm.get(e.name), std::string(e.section) + "/" + e.name, file, e.unit, e.lo, e.hi);
  }
}

// The entries a scenario that runs a simulation shares: Time, Output and a subsection
// "Material <name>" per material, with its defaults.
inline void declare_run_entries(dealii::ParameterHandler& prm, const std::vector<std::pair<std::string, dem::Material>>& materials) {
  dem::TimeParameters::declare_parameters(prm);
  dem::OutputParameters::declare_parameters(prm);
  for (const auto& [name, m] : materials) dem::MaterialParameters::declare_parameters(prm, name, m);
}

}  // namespace scenarios::parameter_table
