#include "analysis/csv_fields.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cmath>
#include <system_error>

#include "dem/errors.h"

namespace analysis::csv {

std::size_t column_index(const std::vector<std::string_view>& header, std::string_view name) {
  const auto it = std::find(header.begin(), header.end(), name);
  return it == header.end() ? std::string_view::npos : static_cast<std::size_t>(it - header.begin());
}

std::string_view trim(std::string_view s) {
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields.push_back(trim(line.substr(start)));
      return fields;
    }
    fields.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

bool data_fields(std::string_view line, std::size_t line_no, std::vector<std::string_view>& fields) {
  if (line_no == 1 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);  // BOM
  line = trim(line);
  if (line.empty() || line.front() == '#') return false;
  fields = split_fields(line);
  return true;
}

std::vector<std::size_t> column_indices(const std::vector<std::string_view>& header, const char* const* names,
                                        std::size_t n, const std::string& where) {
  std::vector<std::size_t> index(n);
  for (std::size_t c = 0; c < n; ++c) {
    index[c] = column_index(header, names[c]);
    if (index[c] == std::string_view::npos) throw dem::InputError(where + "missing column '" + names[c] + "' in the header");
  }
  return index;
}

bool parse_double(std::string_view s, double& value) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  return ec == std::errc() && end == s.data() + s.size() && std::isfinite(value);
}

}  // namespace analysis::csv
