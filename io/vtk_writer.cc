#include "io/vtk_writer.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "dem/errors.h"
#include "io/number_format.h"

namespace dem {

namespace {

bool host_is_little_endian() {
  const std::uint32_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// Appends n values as little-endian bytes.
template <typename T>
void append_le(std::string& out, const T* values, std::size_t n) {
  static_assert(std::is_arithmetic_v<T>, "only arithmetic values are written");
  if (n == 0) return;
  const std::size_t start = out.size();
  out.resize(start + n * sizeof(T));
  char* dst = &out[start];
  std::memcpy(dst, values, n * sizeof(T));
  if (!host_is_little_endian()) {
    for (std::size_t i = 0; i < n; ++i)
      std::reverse(dst + i * sizeof(T), dst + (i + 1) * sizeof(T));
  }
}

// Round-trip-safe text of a double (%.17g).
std::string format_double(double v) { return format_number(v, 17); }

std::string xml_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

template <typename T>
struct VtkType;
template <>
struct VtkType<double> {
  static constexpr const char* name = "Float64";
};
template <>
struct VtkType<std::int64_t> {
  static constexpr const char* name = "Int64";
};
template <>
struct VtkType<std::int32_t> {
  static constexpr const char* name = "Int32";
};
template <>
struct VtkType<std::uint8_t> {
  static constexpr const char* name = "UInt8";
};

// Collects the appended-data section: each array is a UInt64 byte count followed by the raw
// little-endian values; the offset in the DataArray tag is relative to the byte after '_'.
class AppendedData {
 public:
  // Stores the values and returns the DataArray element that refers to them.
  template <typename T>
  std::string array(const std::string& indent, const char* name, int n_components,
                    const std::vector<T>& values) {
    const std::uint64_t offset = bytes_.size();
    const std::uint64_t n_bytes = values.size() * sizeof(T);
    append_le(bytes_, &n_bytes, 1);
    append_le(bytes_, values.data(), values.size());
    std::string tag = indent + "<DataArray type=\"" + VtkType<T>::name + "\"";
    if (name != nullptr) tag += std::string(" Name=\"") + name + "\"";
    tag += " NumberOfComponents=\"" + std::to_string(n_components) +
           "\" format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
    return tag;
  }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

// Writes `content` to path + ".tmp" and renames it onto path.
void write_atomically(const std::string& path, const std::string& content, const char* what) {
  const std::string tmp = path + ".tmp";
  auto fail = [&](const std::string& step, int err) {
    std::remove(tmp.c_str());
    std::string msg = std::string("cannot write ") + what + " '" + path + "' (" + step;
    if (err != 0) msg += std::string(": ") + std::strerror(err);
    throw InputError(msg + ")");
  };
  errno = 0;
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) fail("opening '" + tmp + "'", errno);
  errno = 0;
  const std::size_t written = std::fwrite(content.data(), 1, content.size(), f);
  const int write_err = errno;
  const bool write_ok = written == content.size() && std::ferror(f) == 0;
  errno = 0;
  const int close_res = std::fclose(f);
  const int close_err = errno;
  if (!write_ok) fail("writing '" + tmp + "'", write_err);
  if (close_res != 0) fail("closing '" + tmp + "'", close_err);
  errno = 0;
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail("renaming '" + tmp + "'", errno);
}

const char* const kHeaderUnstructured =
    "<?xml version=\"1.0\"?>\n"
    "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" "
    "header_type=\"UInt64\">\n"
    "  <UnstructuredGrid>\n";
const char* const kHeaderPoly =
    "<?xml version=\"1.0\"?>\n"
    "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
    "header_type=\"UInt64\">\n"
    "  <PolyData>\n";

// Closes the piece and the grid element and appends the binary section.
std::string finish(std::string xml, const char* grid, const AppendedData& data) {
  xml += "    </Piece>\n  </";
  xml += grid;
  xml += ">\n  <AppendedData encoding=\"raw\">\n_";
  xml += data.bytes();
  xml += "\n  </AppendedData>\n</VTKFile>\n";
  return xml;
}

constexpr const char* kArrayIndent = "        ";

}  // namespace

void write_particles_vtu(const std::string& path, const ParticleData& p) {
  const std::size_t n = p.n_owned();
  AppendedData data;
  std::string xml = kHeaderUnstructured;
  xml += "    <Piece NumberOfPoints=\"" + std::to_string(n) + "\" NumberOfCells=\"" +
         std::to_string(n) + "\">\n";

  auto interleave = [n](const SoaArray<double>& a, const SoaArray<double>& b,
                        const SoaArray<double>& c) {
    std::vector<double> v(3 * n);
    for (std::size_t i = 0; i < n; ++i) {
      v[3 * i] = a[i];
      v[3 * i + 1] = b[i];
      v[3 * i + 2] = c[i];
    }
    return v;
  };

  xml += "      <PointData>\n";
  xml +=
      data.array(kArrayIndent, "id", 1, std::vector<std::int64_t>(p.id.begin(), p.id.begin() + n));
  xml += data.array(kArrayIndent, "radius", 1,
                    std::vector<double>(p.radius.begin(), p.radius.begin() + n));
  xml += data.array(kArrayIndent, "velocity", 3, interleave(p.vx, p.vy, p.vz));
  xml += data.array(kArrayIndent, "angular_velocity", 3, interleave(p.wx, p.wy, p.wz));
  xml += data.array(kArrayIndent, "force", 3, interleave(p.fx, p.fy, p.fz));
  std::vector<std::int32_t> material(n);
  for (std::size_t i = 0; i < n; ++i) material[i] = static_cast<std::int32_t>(p.material[i]);
  xml += data.array(kArrayIndent, "material", 1, material);
  xml += "      </PointData>\n";

  xml += "      <Points>\n";
  xml += data.array(kArrayIndent, "Points", 3, interleave(p.x, p.y, p.z));
  xml += "      </Points>\n";

  std::vector<std::int64_t> connectivity(n), offsets(n);
  for (std::size_t i = 0; i < n; ++i) {
    connectivity[i] = static_cast<std::int64_t>(i);
    offsets[i] = static_cast<std::int64_t>(i + 1);
  }
  const std::vector<std::uint8_t> types(n, 1);  // VTK_VERTEX
  xml += "      <Cells>\n";
  xml += data.array(kArrayIndent, "connectivity", 1, connectivity);
  xml += data.array(kArrayIndent, "offsets", 1, offsets);
  xml += data.array(kArrayIndent, "types", 1, types);
  xml += "      </Cells>\n";

  write_atomically(path, finish(std::move(xml), "UnstructuredGrid", data), "VTK particle file");
}

void write_contacts_vtp(const std::string& path, const std::vector<ContactForceRecord>& c) {
  const std::size_t n = c.size();
  AppendedData data;
  std::string xml = kHeaderPoly;
  xml += "    <Piece NumberOfPoints=\"" + std::to_string(2 * n) +
         "\" NumberOfVerts=\"0\" NumberOfLines=\"" + std::to_string(n) +
         "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";

  std::vector<double> points(6 * n), fn(3 * n), ft(3 * n), fn_mag(n), ft_mag(n);
  std::vector<std::int64_t> connectivity(2 * n), offsets(n);
  for (std::size_t i = 0; i < n; ++i) {
    const ContactForceRecord& r = c[i];
    for (int k = 0; k < 3; ++k) {
      points[6 * i + k] = r.a[k];
      points[6 * i + 3 + k] = r.b[k];
      fn[3 * i + k] = r.normal_force[k];
      ft[3 * i + k] = r.tangential_force[k];
    }
    fn_mag[i] = norm(r.normal_force);
    ft_mag[i] = norm(r.tangential_force);
    connectivity[2 * i] = static_cast<std::int64_t>(2 * i);
    connectivity[2 * i + 1] = static_cast<std::int64_t>(2 * i + 1);
    offsets[i] = static_cast<std::int64_t>(2 * i + 2);
  }

  xml += "      <CellData>\n";
  xml += data.array(kArrayIndent, "normal_force", 3, fn);
  xml += data.array(kArrayIndent, "tangential_force", 3, ft);
  xml += data.array(kArrayIndent, "normal_force_magnitude", 1, fn_mag);
  xml += data.array(kArrayIndent, "tangential_force_magnitude", 1, ft_mag);
  xml += "      </CellData>\n";
  xml += "      <Points>\n";
  xml += data.array(kArrayIndent, "Points", 3, points);
  xml += "      </Points>\n";
  xml += "      <Lines>\n";
  xml += data.array(kArrayIndent, "connectivity", 1, connectivity);
  xml += data.array(kArrayIndent, "offsets", 1, offsets);
  xml += "      </Lines>\n";

  write_atomically(path, finish(std::move(xml), "PolyData", data), "VTK contact file");
}

void write_mesh_vtp(const std::string& path, const TriangleMesh& mesh,
                    const std::vector<Vec3>& force_per_triangle) {
  const std::size_t nt = mesh.n_triangles();
  const std::size_t nv = mesh.vertices.size();
  if (!force_per_triangle.empty() && force_per_triangle.size() != nt) {
    throw std::invalid_argument("write_mesh_vtp: " + std::to_string(force_per_triangle.size()) +
                                " forces for " + std::to_string(nt) + " triangles ('" + path +
                                "')");
  }
  AppendedData data;
  std::string xml = kHeaderPoly;
  xml += "    <Piece NumberOfPoints=\"" + std::to_string(nv) +
         "\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"" +
         std::to_string(nt) + "\">\n";

  std::vector<double> points(3 * nv);
  for (std::size_t i = 0; i < nv; ++i) {
    points[3 * i] = mesh.vertices[i].x;
    points[3 * i + 1] = mesh.vertices[i].y;
    points[3 * i + 2] = mesh.vertices[i].z;
  }
  std::vector<double> force(3 * nt, 0.0), pressure(nt, 0.0);
  std::vector<std::int64_t> connectivity(3 * nt), offsets(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = mesh.triangles[t][k];
      if (v >= nv) {
        throw std::invalid_argument("write_mesh_vtp: triangle " + std::to_string(t) +
                                    " refers to vertex " + std::to_string(v) + " of " +
                                    std::to_string(nv) + " ('" + path + "')");
      }
      connectivity[3 * t + k] = static_cast<std::int64_t>(v);
    }
    offsets[t] = static_cast<std::int64_t>(3 * t + 3);
    if (!force_per_triangle.empty()) {
      const Vec3& f = force_per_triangle[t];
      force[3 * t] = f.x;
      force[3 * t + 1] = f.y;
      force[3 * t + 2] = f.z;
      const double area = mesh.area(t);
      if (area > 0.0) pressure[t] = dot(f, mesh.normal(t)) / area;
    }
  }

  xml += "      <CellData>\n";
  xml += data.array(kArrayIndent, "force", 3, force);
  xml += data.array(kArrayIndent, "pressure", 1, pressure);
  xml += "      </CellData>\n";
  xml += "      <Points>\n";
  xml += data.array(kArrayIndent, "Points", 3, points);
  xml += "      </Points>\n";
  xml += "      <Polys>\n";
  xml += data.array(kArrayIndent, "connectivity", 1, connectivity);
  xml += data.array(kArrayIndent, "offsets", 1, offsets);
  xml += "      </Polys>\n";

  write_atomically(path, finish(std::move(xml), "PolyData", data), "VTK mesh file");
}

PvdSeries::PvdSeries(std::string pvd_path) : path_(std::move(pvd_path)) {}

void PvdSeries::add(double time, const std::string& file_relative_to_pvd, int part) {
  if (!std::isfinite(time)) {
    throw std::invalid_argument("PvdSeries::add: time is not finite ('" + path_ + "')");
  }
  entries_.push_back({time, file_relative_to_pvd, part});
  try {
    write();
  } catch (...) {
    entries_.pop_back();
    throw;
  }
}

void PvdSeries::write() const {
  std::string xml =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "  <Collection>\n";
  for (const Entry& e : entries_) {
    xml += "    <DataSet timestep=\"" + format_double(e.time) + "\" group=\"\" part=\"" +
           std::to_string(e.part) + "\" file=\"" + xml_escape(e.file) + "\"/>\n";
  }
  xml += "  </Collection>\n</VTKFile>\n";
  write_atomically(path_, xml, "ParaView collection file");
}

}  // namespace dem
