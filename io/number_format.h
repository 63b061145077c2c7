#pragma once
// The project's one number formatter: the text of a double as printf writes it in the C
// locale, whatever the global locale is. Header-only and self-contained, so that every room
// may use it (tests/tools/check_rooms.py); each caller states its precision, which fixes
// the bytes of its output.
#include <charconv>
#include <string>

namespace dem {

// Appends v as "%.<digits>g" would print it (digits significant digits, the shorter of the
// fixed and the exponent form, no trailing zeros).
inline void append_number(std::string& out, double v, int digits) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, digits);
  out.append(buf, res.ptr);
}

// v as "%.<digits>g" would print it.
inline std::string format_number(double v, int digits) {
  std::string s;
  append_number(s, v, digits);
  return s;
}

// v as "%.<decimals>f" would print it (a fixed number of decimals).
inline std::string format_fixed(double v, int decimals) {
  char buf[400];  // DBL_MAX in fixed notation has 309 digits before the point
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  return std::string(buf, res.ptr);
}

// A duration as h:mm:ss, rounded to the second ("1:02:03"; negative durations as 0:00:00).
inline std::string format_duration(double seconds) {
  const long s = seconds > 0 ? static_cast<long>(seconds + 0.5) : 0;
  const long m = (s / 60) % 60, r = s % 60;
  return std::to_string(s / 3600) + (m < 10 ? ":0" : ":") + std::to_string(m) + (r < 10 ? ":0" : ":") +
         std::to_string(r);
}

}  // namespace dem
