// STL input and output for TriangleMesh.
#include "io/stl.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "dem/errors.h"

namespace dem {

namespace {

using Soup = std::vector<std::array<Vec3, 3>>;

constexpr std::size_t kHeaderBytes = 80;
constexpr std::size_t kBinaryPrefix = 84;  // header + uint32 triangle count
constexpr std::size_t kTriangleBytes = 50;
constexpr double kMaxStlCoordinate = 1.0e4;  // m: a coordinate beyond 10 km is absurd here

std::uint32_t read_u32_le(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

float read_f32_le(const unsigned char* p) {
  const std::uint32_t bits = read_u32_le(p);
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

void put_u32_le(std::string& out, std::uint32_t v) {
  for (int b = 0; b < 4; ++b) out.push_back(static_cast<char>((v >> (8 * b)) & 0xFFu));
}

void put_f32_le(std::string& out, float f) {
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  put_u32_le(out, bits);
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Printable, bounded copy of a token for a one-line message.
std::string quote(const std::string& token) {
  std::string s;
  for (const char c : token.substr(0, 40))
    s.push_back(std::isprint(static_cast<unsigned char>(c)) ? c : '?');
  if (token.size() > 40) s += "...";
  return "'" + s + "'";
}

bool starts_with_solid(const std::string& data) {
  std::size_t i = 0;
  while (i < data.size() && std::isspace(static_cast<unsigned char>(data[i]))) ++i;
  return data.size() - i >= 5 && lower(data.substr(i, 5)) == "solid";
}

Soup parse_binary(const std::string& path, const std::string& data) {
  const auto* bytes = reinterpret_cast<const unsigned char*>(data.data());
  const std::uint32_t n = read_u32_le(bytes + kHeaderBytes);
  Soup soup;
  soup.reserve(n);
  for (std::uint32_t t = 0; t < n; ++t) {
    // Skip the stored normal (12 bytes); the attribute word follows the vertices.
    const unsigned char* p = bytes + kBinaryPrefix + kTriangleBytes * t + 12;
    std::array<Vec3, 3> tri;
    for (int k = 0; k < 3; ++k) {
      const double x = read_f32_le(p + 12 * k);
      const double y = read_f32_le(p + 12 * k + 4);
      const double z = read_f32_le(p + 12 * k + 8);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
        throw InputError(path + ": binary STL triangle " + std::to_string(t + 1) +
                         ": non-finite vertex coordinate");
      tri[k] = {x, y, z};
    }
    soup.push_back(tri);
  }
  return soup;
}

// Whitespace tokenizer that tracks line numbers.
class Tokens {
 public:
  explicit Tokens(const std::string& data) : data_(data) {}

  // Next token, or false at end of input.
  bool next(std::string& token) {
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) {
      if (data_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= data_.size()) return false;
    const std::size_t start = pos_;
    while (pos_ < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    token.assign(data_, start, pos_ - start);
    token_line_ = line_;
    return true;
  }

  // Skips a name after 'solid' / 'endsolid': the rest of the line, stopping early at a token
  // equal to `stop` (case-insensitive), so that single-line files still parse.
  void skip_name(const char* stop) {
    std::string token;
    for (;;) {
      const std::size_t pos = pos_;
      const int line = line_, token_line = token_line_;
      if (!next(token) || line_ != line || lower(token) == stop) {
        pos_ = pos;
        line_ = line;
        token_line_ = token_line;
        return;
      }
    }
  }

  // Line of the last token read.
  int line() const { return token_line_; }

 private:
  const std::string& data_;
  std::size_t pos_ = 0;
  int line_ = 1;
  int token_line_ = 1;
};

Soup parse_ascii(const std::string& path, const std::string& data, std::vector<int>& facet_lines) {
  Tokens tokens(data);
  std::string tok;
  Soup soup;
  std::size_t facet = 0;  // 1-based number of the facet being read
  bool in_facet = false;

  auto where = [&]() { return path + ": line " + std::to_string(tokens.line()) + ": "; };
  auto need = [&]() {
    if (!tokens.next(tok)) {
      if (in_facet)
        throw InputError(path + ": ASCII STL ends inside facet " + std::to_string(facet) +
                         " (line " + std::to_string(tokens.line()) + ")");
      throw InputError(path + ": ASCII STL ends unexpectedly (line " +
                       std::to_string(tokens.line()) + ")");
    }
  };
  auto expect = [&](const char* word) {
    need();
    if (lower(tok) != word)
      throw InputError(where() + "expected '" + word + "', found " + quote(tok));
  };
  auto number = [&]() {
    need();
    const char* first = tok.data();
    const char* last = first + tok.size();
    if (first != last && *first == '+') ++first;
    double v = 0.0;
    const auto r = std::from_chars(first, last, v);
    if (r.ec != std::errc() || r.ptr != last)
      throw InputError(where() + "non-numeric vertex coordinate " + quote(tok));
    if (!std::isfinite(v)) throw InputError(where() + "non-finite vertex coordinate " + quote(tok));
    return v;
  };

  expect("solid");
  tokens.skip_name("facet");
  bool solid_open = true;
  while (tokens.next(tok)) {
    const std::string word = lower(tok);
    if (!solid_open) {
      // Several solids may follow one another.
      if (word != "solid") throw InputError(where() + "expected 'solid', found " + quote(tok));
      tokens.skip_name("facet");
      solid_open = true;
      continue;
    }
    if (word == "endsolid") {
      tokens.skip_name("solid");
      solid_open = false;
      continue;
    }
    if (word != "facet")
      throw InputError(where() + "expected 'facet' or 'endsolid', found " + quote(tok));
    ++facet;
    in_facet = true;
    facet_lines.push_back(tokens.line());
    expect("normal");
    for (int k = 0; k < 3; ++k) need();  // stored normal, recomputed later
    expect("outer");
    expect("loop");
    std::array<Vec3, 3> tri;
    for (int k = 0; k < 3; ++k) {
      expect("vertex");
      const double x = number();
      const double y = number();
      const double z = number();
      tri[k] = {x, y, z};
    }
    expect("endloop");
    expect("endfacet");
    in_facet = false;
    soup.push_back(tri);
  }
  return soup;
}

void check_options(const std::string& path, double scale, double weld_tolerance_relative) {
  if (!(scale > 0.0) || !std::isfinite(scale))
    throw InputError(path + ": STL scale must be positive and finite, got " +
                     std::to_string(scale));
  if (!(weld_tolerance_relative >= 0.0) || !std::isfinite(weld_tolerance_relative))
    throw InputError(path + ": STL weld tolerance must be finite and >= 0, got " +
                     std::to_string(weld_tolerance_relative));
}

}  // namespace

TriangleMesh read_stl(const std::string& path, double scale, double weld_tolerance_relative) {
  check_options(path, scale, weld_tolerance_relative);

  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open STL file");
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path + ": error while reading STL file");
  return parse_stl(data, path, scale, weld_tolerance_relative);
}

TriangleMesh parse_stl(const std::string& data, const std::string& path, double scale,
                       double weld_tolerance_relative) {
  check_options(path, scale, weld_tolerance_relative);
  Soup soup;
  std::vector<int> facet_lines;  // ASCII: line of each facet keyword
  bool binary = false;
  if (data.size() >= kBinaryPrefix) {
    const std::uint64_t n =
        read_u32_le(reinterpret_cast<const unsigned char*>(data.data()) + kHeaderBytes);
    binary = data.size() == kBinaryPrefix + kTriangleBytes * n;
  }
  if (binary) {
    soup = parse_binary(path, data);
  } else if (starts_with_solid(data)) {
    soup = parse_ascii(path, data, facet_lines);
  } else if (data.size() >= kBinaryPrefix) {
    const std::uint64_t n =
        read_u32_le(reinterpret_cast<const unsigned char*>(data.data()) + kHeaderBytes);
    const std::uint64_t body = data.size() - kBinaryPrefix;
    const std::uint64_t held = body / kTriangleBytes;
    const std::uint64_t extra = body % kTriangleBytes;
    std::string msg = path + (held < n ? ": truncated binary STL" : ": binary STL size mismatch") +
                      ": header says " + std::to_string(n) + " triangles, file holds " +
                      std::to_string(held);
    if (extra != 0) msg += " (plus " + std::to_string(extra) + " stray bytes)";
    throw InputError(msg);
  } else {
    throw InputError(path + ": not an STL file (" + std::to_string(data.size()) +
                     " bytes, too short for binary STL and no 'solid' keyword)");
  }

  if (soup.empty()) throw InputError(path + ": STL file contains no triangles");

  auto triangle = [&](std::size_t t) {
    std::string s = "triangle " + std::to_string(t + 1);
    if (t < facet_lines.size()) s += " (facet on line " + std::to_string(facet_lines[t]) + ")";
    return s;
  };
  Vec3 lo = soup[0][0], hi = soup[0][0];
  for (std::size_t t = 0; t < soup.size(); ++t)
    for (auto& v : soup[t]) {
      v *= scale;
      for (const double c : {v.x, v.y, v.z})
        if (!(std::fabs(c) <= kMaxStlCoordinate)) {
          char buf[32];
          std::snprintf(buf, sizeof buf, "%.6g", c);
          char lim[32];
          std::snprintf(lim, sizeof lim, "%g", kMaxStlCoordinate);
          throw InputError(path + ": " + triangle(t) + ": vertex coordinate " + buf +
                           " m (after the scale factor) is absurd; allowed: [-" + lim + ", " +
                           lim + "] m");
        }
      lo = {std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z)};
      hi = {std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z)};
    }
  const double tol = weld_tolerance_relative * norm(hi - lo);
  std::vector<std::size_t> degenerate;
  TriangleMesh mesh;
  try {
    mesh = TriangleMesh::from_soup(soup, tol, &degenerate);
  } catch (const std::invalid_argument& e) {
    throw InputError(path + ": " + e.what());
  }
  if (mesh.triangles.empty())
    throw InputError(path + ": STL file contains no non-degenerate triangles (all " +
                     std::to_string(soup.size()) + " have zero area)");
  if (!degenerate.empty())
    throw InputError(path + ": " + triangle(degenerate.front()) +
                     " has zero area (coinciding or collinear vertices)" +
                     (degenerate.size() > 1
                          ? "; " + std::to_string(degenerate.size()) + " such triangles of " +
                                std::to_string(soup.size())
                          : std::string()) +
                     "; remove them from the mesh");
  return mesh;
}

void write_stl_binary(const std::string& path, const TriangleMesh& mesh,
                      const std::string& header) {
  if (mesh.triangles.size() > 0xFFFFFFFFull)
    throw InputError(path + ": too many triangles for binary STL");
  std::string out;
  out.reserve(kBinaryPrefix + kTriangleBytes * mesh.triangles.size());
  out.append(header.substr(0, kHeaderBytes));
  out.resize(kHeaderBytes, '\0');
  put_u32_le(out, static_cast<std::uint32_t>(mesh.triangles.size()));
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Vec3 n = mesh.normal(t);
    put_f32_le(out, static_cast<float>(n.x));
    put_f32_le(out, static_cast<float>(n.y));
    put_f32_le(out, static_cast<float>(n.z));
    for (int k = 0; k < 3; ++k) {
      const Vec3 v = mesh.vertex(t, k);
      put_f32_le(out, static_cast<float>(v.x));
      put_f32_le(out, static_cast<float>(v.y));
      put_f32_le(out, static_cast<float>(v.z));
    }
    out.push_back('\0');  // attribute byte count
    out.push_back('\0');
  }
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw InputError(path + ": cannot open STL file for writing");
  f.write(out.data(), static_cast<std::streamsize>(out.size()));
  f.close();
  if (!f) throw InputError(path + ": error while writing STL file");
}

}  // namespace dem
