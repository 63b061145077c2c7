#include "io/vtk_writer.h"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <initializer_list>
#include <utility>
#include <vector>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkCommand.h>
#include <vtkDoubleArray.h>
#include <vtkIdTypeArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkTypeInt32Array.h>
#include <vtkTypeInt64Array.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLPolyDataWriter.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "dem/errors.h"
#include "io/number_format.h"

namespace dem {

namespace {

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

// Collects the messages of a VTK writer's errors (instead of VTK's own printing to stderr).
class ErrorCollector : public vtkCommand {
 public:
  static ErrorCollector* New() { return new ErrorCollector; }
  void Execute(vtkObject*, unsigned long, void* data) override {
    if (data != nullptr) message_ = static_cast<const char*>(data);
  }
  const std::string& message() const { return message_; }

 private:
  std::string message_;
};

// Hands `values` to VTK without a copy (VTK only reads them; the vector must outlive the write).
template <typename Array, typename T>
vtkSmartPointer<Array> wrap(const char* name, int components, std::vector<T>& values) {
  auto a = vtkSmartPointer<Array>::New();
  if (name != nullptr) a->SetName(name);
  a->SetNumberOfComponents(components);
  if (!values.empty()) a->SetArray(values.data(), static_cast<vtkIdType>(values.size()), 1);
  return a;
}

// Interleaved x, y, z of three arrays' first n values.
std::vector<double> interleave(const SoaArray<double>& a, const SoaArray<double>& b, const SoaArray<double>& c,
                               std::size_t n) {
  std::vector<double> v(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    v[3 * i] = a[i];
    v[3 * i + 1] = b[i];
    v[3 * i + 2] = c[i];
  }
  return v;
}

// The cells' offsets (n + 1 values, the last the connectivity's length) and connectivity, kept
// alive beside the cell array that refers to them.
struct Cells {
  std::vector<vtkIdType> offsets{0}, connectivity;
  vtkNew<vtkCellArray> array;
  void add(std::initializer_list<vtkIdType> points) {
    connectivity.insert(connectivity.end(), points);
    offsets.push_back(static_cast<vtkIdType>(connectivity.size()));
  }
  vtkCellArray* finish() {
    array->SetData(wrap<vtkIdTypeArray>(nullptr, 1, offsets), wrap<vtkIdTypeArray>(nullptr, 1, connectivity));
    return array;
  }
};

vtkSmartPointer<vtkPoints> make_points(std::vector<double>& xyz) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetData(wrap<vtkDoubleArray>(nullptr, 3, xyz));
  return points;
}

// Writes `data` with VTK's XML writer (appended raw binary, UInt64 headers, 64-bit ids, little
// endian) to path + ".tmp", then renames it onto path.
template <typename Writer>
void write_vtk_atomically(const std::string& path, vtkDataObject* data, const char* what) {
  const std::string tmp = path + ".tmp";
  vtkNew<Writer> w;
  vtkNew<ErrorCollector> errors;
  w->AddObserver(vtkCommand::ErrorEvent, errors);
  w->SetFileName(tmp.c_str());
  w->SetInputData(data);
  w->SetDataModeToAppended();
  w->EncodeAppendedDataOff();
  w->SetHeaderTypeToUInt64();
  w->SetIdTypeToInt64();
  w->SetByteOrderToLittleEndian();
  w->SetCompressorTypeToNone();
  if (w->Write() != 1 || w->GetErrorCode() != 0) {
    std::remove(tmp.c_str());
    std::string why = "writing '" + tmp + "'";
    if (!errors->message().empty()) why += ": " + errors->message();
    else if (w->GetErrorCode() != 0) why += ": VTK error code " + std::to_string(w->GetErrorCode());
    throw InputError(std::string("cannot write ") + what + " '" + path + "' (" + why + ")");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp.c_str());
    throw InputError(std::string("cannot write ") + what + " '" + path + "' (renaming '" + tmp + "': " +
                     std::strerror(e) + ")");
  }
}
}  // namespace

void write_particles_vtu(const std::string& path, const ParticleData& p) {
  const std::size_t n = p.n_owned();
  std::vector<double> xyz = interleave(p.x, p.y, p.z, n), v = interleave(p.vx, p.vy, p.vz, n),
                      w = interleave(p.wx, p.wy, p.wz, n), f = interleave(p.fx, p.fy, p.fz, n),
                      radius(p.radius.begin(), p.radius.begin() + n);
  std::vector<vtkTypeInt64> id(p.id.begin(), p.id.begin() + n);
  std::vector<std::int32_t> material(n);
  for (std::size_t i = 0; i < n; ++i) material[i] = static_cast<std::int32_t>(p.material[i]);
  Cells cells;
  cells.connectivity.reserve(n);
  cells.offsets.reserve(n + 1);
  for (std::size_t i = 0; i < n; ++i) cells.add({static_cast<vtkIdType>(i)});

  vtkNew<vtkUnstructuredGrid> grid;
  grid->SetPoints(make_points(xyz));
  grid->SetCells(VTK_VERTEX, cells.finish());
  vtkPointData* pd = grid->GetPointData();
  pd->AddArray(wrap<vtkTypeInt64Array>("id", 1, id));
  pd->AddArray(wrap<vtkDoubleArray>("radius", 1, radius));
  pd->AddArray(wrap<vtkDoubleArray>("velocity", 3, v));
  pd->AddArray(wrap<vtkDoubleArray>("angular_velocity", 3, w));
  pd->AddArray(wrap<vtkDoubleArray>("force", 3, f));
  pd->AddArray(wrap<vtkTypeInt32Array>("material", 1, material));
  write_vtk_atomically<vtkXMLUnstructuredGridWriter>(path, grid, "VTK particle file");
}

void write_contacts_vtp(const std::string& path, const std::vector<ContactForceRecord>& c) {
  const std::size_t n = c.size();
  std::vector<double> points(6 * n), fn(3 * n), ft(3 * n), fn_mag(n), ft_mag(n);
  Cells lines;
  lines.connectivity.reserve(2 * n);
  lines.offsets.reserve(n + 1);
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
    lines.add({static_cast<vtkIdType>(2 * i), static_cast<vtkIdType>(2 * i + 1)});
  }
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(make_points(points));
  poly->SetLines(lines.finish());
  vtkCellData* cd = poly->GetCellData();
  cd->AddArray(wrap<vtkDoubleArray>("normal_force", 3, fn));
  cd->AddArray(wrap<vtkDoubleArray>("tangential_force", 3, ft));
  cd->AddArray(wrap<vtkDoubleArray>("normal_force_magnitude", 1, fn_mag));
  cd->AddArray(wrap<vtkDoubleArray>("tangential_force_magnitude", 1, ft_mag));
  write_vtk_atomically<vtkXMLPolyDataWriter>(path, poly, "VTK contact file");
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
  std::vector<double> points(3 * nv);
  for (std::size_t i = 0; i < nv; ++i) {
    points[3 * i] = mesh.vertices[i].x;
    points[3 * i + 1] = mesh.vertices[i].y;
    points[3 * i + 2] = mesh.vertices[i].z;
  }
  std::vector<double> force(3 * nt, 0.0), pressure(nt, 0.0);
  Cells polys;
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = mesh.triangles[t][k];
      if (v >= nv) {
        throw std::invalid_argument("write_mesh_vtp: triangle " + std::to_string(t) +
                                    " refers to vertex " + std::to_string(v) + " of " +
                                    std::to_string(nv) + " ('" + path + "')");
      }
    }
    polys.add({mesh.triangles[t][0], mesh.triangles[t][1], mesh.triangles[t][2]});
    if (!force_per_triangle.empty()) {
      const Vec3& f = force_per_triangle[t];
      force[3 * t] = f.x;
      force[3 * t + 1] = f.y;
      force[3 * t + 2] = f.z;
      const double area = mesh.area(t);
      if (area > 0.0) pressure[t] = dot(f, mesh.normal(t)) / area;
    }
  }
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(make_points(points));
  poly->SetPolys(polys.finish());
  vtkCellData* cd = poly->GetCellData();
  cd->AddArray(wrap<vtkDoubleArray>("force", 3, force));
  cd->AddArray(wrap<vtkDoubleArray>("pressure", 1, pressure));
  write_vtk_atomically<vtkXMLPolyDataWriter>(path, poly, "VTK mesh file");
}
namespace {
// A parallel-XML summary: `type` (PUnstructuredGrid or PPolyData), the data arrays as
// (point or cell, name, type, components), Float64 points, one Piece per file.
struct SummaryArray {
  bool point;
  const char* name;
  const char* type;
  int components;
};

void write_summary(const std::string& path, const char* type, std::initializer_list<SummaryArray> arrays,
                   const std::vector<std::string>& pieces, const char* what) {
  std::string xml = std::string("<?xml version=\"1.0\"?>\n<VTKFile type=\"") + type +
                    "\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <" + type +
                    " GhostLevel=\"0\">\n";
  for (const bool point : {true, false}) {
    std::string block;
    for (const SummaryArray& a : arrays)
      if (a.point == point)
        block += std::string("      <PDataArray type=\"") + a.type + "\" Name=\"" + a.name +
                 "\" NumberOfComponents=\"" + std::to_string(a.components) + "\"/>\n";
    if (!block.empty()) xml += std::string(point ? "    <PPointData>\n" : "    <PCellData>\n") + block +
                               (point ? "    </PPointData>\n" : "    </PCellData>\n");
  }
  xml += "    <PPoints>\n      <PDataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"/>\n"
         "    </PPoints>\n";
  for (const std::string& f : pieces) xml += "    <Piece Source=\"" + xml_escape(f) + "\"/>\n";
  xml += std::string("  </") + type + ">\n</VTKFile>\n";
  write_atomically(path, xml, what);
}
}  // namespace

void write_particles_pvtu(const std::string& path, const std::vector<std::string>& pieces) {
  write_summary(path, "PUnstructuredGrid",
                {{true, "id", "Int64", 1}, {true, "radius", "Float64", 1}, {true, "velocity", "Float64", 3},
                 {true, "angular_velocity", "Float64", 3}, {true, "force", "Float64", 3},
                 {true, "material", "Int32", 1}},
                pieces, "VTK particle summary file");
}

void write_contacts_pvtp(const std::string& path, const std::vector<std::string>& pieces) {
  write_summary(path, "PPolyData",
                {{false, "normal_force", "Float64", 3}, {false, "tangential_force", "Float64", 3},
                 {false, "normal_force_magnitude", "Float64", 1}, {false, "tangential_force_magnitude", "Float64", 1}},
                pieces, "VTK contact summary file");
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
