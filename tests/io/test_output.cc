// VTK XML, .pvd and CSV output: files are read back with VTK's own readers and compared with
// what was written.
#include <gtest/gtest.h>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkIdList.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkType.h>
#include <vtkUnstructuredGrid.h>
#include <vtkVariant.h>
#include <vtkXMLDataElement.h>
#include <vtkXMLDataParser.h>
#include <vtkXMLPPolyDataReader.h>
#include <vtkXMLPUnstructuredGridReader.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLUnstructuredGridReader.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "io/csv_writer.h"
#include "dem/errors.h"
#include "dem/particles.h"
#include "dem/triangle_mesh.h"
#include "dem/vec3.h"
#include "io/vtk_writer.h"

namespace dem {
namespace {

namespace fs = std::filesystem;

// Records errors and warnings raised by a VTK reader or its parser.
class ErrorObserver : public vtkCommand {
 public:
  static ErrorObserver* New() { return new ErrorObserver; }
  void Execute(vtkObject*, unsigned long event, void* data) override {
    ++count;
    message += (event == vtkCommand::ErrorEvent ? "error: " : "warning: ");
    if (data != nullptr) message += static_cast<const char*>(data);
    message += '\n';
  }
  int count = 0;
  std::string message;
};

template <typename Reader>
void watch(Reader* reader, ErrorObserver* obs) {
  reader->AddObserver(vtkCommand::ErrorEvent, obs);
  reader->AddObserver(vtkCommand::WarningEvent, obs);
  reader->SetReaderErrorObserver(obs);
  reader->SetParserErrorObserver(obs);
}

// Reads a file with a VTK XML reader; any reader or parser error fails the test.
template <typename Reader>
auto read_vtk(const fs::path& path) {
  vtkNew<Reader> reader;
  vtkNew<ErrorObserver> obs;
  watch(reader.Get(), obs.Get());
  EXPECT_TRUE(reader->CanReadFile(path.string().c_str())) << path;
  reader->SetFileName(path.string().c_str());
  reader->Update();
  EXPECT_EQ(obs->count, 0) << path << "\n" << obs->message;
  return vtkSmartPointer<std::remove_pointer_t<decltype(reader->GetOutput())>>(reader->GetOutput());
}

vtkSmartPointer<vtkUnstructuredGrid> read_vtu(const fs::path& path) {
  return read_vtk<vtkXMLUnstructuredGridReader>(path);
}

vtkSmartPointer<vtkPolyData> read_vtp(const fs::path& path) { return read_vtk<vtkXMLPolyDataReader>(path); }

void expect_close(double actual, double expected, const std::string& what) {
  const double tol = 1e-15 * std::max(std::abs(expected), 1e-300);
  EXPECT_NEAR(actual, expected, tol) << what;
}

// Checks an array's type, shape and values (tuple-major).
void expect_array(vtkDataArray* a, const char* name, int vtk_type, int n_components,
                  const std::vector<double>& expected) {
  ASSERT_NE(a, nullptr) << "missing array " << name;
  EXPECT_EQ(a->GetDataType(), vtk_type) << name;
  ASSERT_EQ(a->GetNumberOfComponents(), n_components) << name;
  ASSERT_EQ(static_cast<std::size_t>(a->GetNumberOfTuples()) * n_components, expected.size())
      << name;
  for (vtkIdType i = 0; i < a->GetNumberOfTuples(); ++i) {
    for (int k = 0; k < n_components; ++k) {
      expect_close(a->GetComponent(i, k), expected[i * n_components + k],
                   std::string(name) + "[" + std::to_string(i) + "][" + std::to_string(k) + "]");
    }
  }
}

std::vector<double> flatten(const std::vector<Vec3>& v) {
  std::vector<double> out;
  for (const Vec3& a : v) {
    out.push_back(a.x);
    out.push_back(a.y);
    out.push_back(a.z);
  }
  return out;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> read_lines(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<double> split_doubles(const std::string& line) {
  std::vector<double> out;
  std::stringstream s(line);
  for (std::string cell; std::getline(s, cell, ',');)
    out.push_back(std::strtod(cell.c_str(), nullptr));
  return out;
}

bool has_tmp_files(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".tmp") return true;
  }
  return false;
}

class OutputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
    dir_ = fs::temp_directory_path() / ("dem_test_output_" + std::string(info->name()) + "_" +
                                        std::to_string(stamp) + "_" + std::to_string(counter++));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  // The file `name` of the test folder written by write(path), which leaves no temporary file.
  template <class Write>
  fs::path written(const std::string& name, Write&& write) {
    const fs::path file = dir_ / name;
    write(file.string());
    EXPECT_FALSE(has_tmp_files(dir_));
    return file;
  }
  fs::path dir_;
};

// Five owned particles with distinct values, plus one ghost that must not be written.
ParticleData make_particles() {
  ParticleData p;
  for (int i = 0; i < 5; ++i) {
    const double s = 1.0 + i;
    const std::size_t k =
        p.add((std::int64_t{1} << 40) + 7 * i, {0.1 * s, -0.2 / s, 1.0 / 3.0 + i}, 1e-3 * s, 2500.0,
              i % 3, {1.5 * s, -2.5, 1e-7 * s}, {10.0 / s, 0.0, -3.0 * s});
    p.fx[k] = -9.81 * s;
    p.fy[k] = 1.0 / 7.0;
    p.fz[k] = 1e5 + s;
  }
  // Ghost copy appended past n_owned().
  for (auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.fx, &p.fy, &p.fz,
                  &p.tx, &p.ty, &p.tz, &p.radius, &p.mass, &p.inv_mass, &p.inv_inertia}) {
    a->push_back(99.0);
  }
  p.material.push_back(42);
  p.id.push_back(-1);
  p.fixed.push_back(0);
  return p;
}

TEST_F(OutputTest, ParticlesVtuRoundTrip) {
  const ParticleData p = make_particles();
  ASSERT_EQ(p.n_owned(), 5u);
  ASSERT_EQ(p.size(), 6u);
  const auto grid = read_vtu(written("particles.vtu", [&](const std::string& f) { write_particles_vtu(f, p); }));
  ASSERT_NE(grid, nullptr);
  const std::size_t n = p.n_owned();
  ASSERT_EQ(grid->GetNumberOfPoints(), static_cast<vtkIdType>(n));
  ASSERT_EQ(grid->GetNumberOfCells(), static_cast<vtkIdType>(n));

  std::vector<double> pts, ids, radius, vel, omega, force, mat;
  for (std::size_t i = 0; i < n; ++i) {
    for (const Vec3& v : {p.position(i)}) pts.insert(pts.end(), {v.x, v.y, v.z});
    for (const Vec3& v : {p.velocity(i)}) vel.insert(vel.end(), {v.x, v.y, v.z});
    for (const Vec3& v : {p.omega(i)}) omega.insert(omega.end(), {v.x, v.y, v.z});
    for (const Vec3& v : {p.force(i)}) force.insert(force.end(), {v.x, v.y, v.z});
    ids.push_back(static_cast<double>(p.id[i]));
    radius.push_back(p.radius[i]);
    mat.push_back(p.material[i]);
  }
  expect_array(grid->GetPoints()->GetData(), "Points", VTK_DOUBLE, 3, pts);
  vtkPointData* pd = grid->GetPointData();
  expect_array(pd->GetArray("id"), "id", VTK_TYPE_INT64, 1, ids);
  expect_array(pd->GetArray("radius"), "radius", VTK_DOUBLE, 1, radius);
  expect_array(pd->GetArray("velocity"), "velocity", VTK_DOUBLE, 3, vel);
  expect_array(pd->GetArray("angular_velocity"), "angular_velocity", VTK_DOUBLE, 3, omega);
  expect_array(pd->GetArray("force"), "force", VTK_DOUBLE, 3, force);
  expect_array(pd->GetArray("material"), "material", VTK_TYPE_INT32, 1, mat);

  // Ids exactly, as 64-bit integers.
  vtkDataArray* id_array = pd->GetArray("id");
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(id_array->GetVariantValue(i).ToTypeInt64(), p.id[i]);
  }

  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) {
    EXPECT_EQ(grid->GetCellType(c), VTK_VERTEX);
    vtkNew<vtkIdList> cell_points;
    grid->GetCellPoints(c, cell_points);
    ASSERT_EQ(cell_points->GetNumberOfIds(), 1);
    EXPECT_EQ(cell_points->GetId(0), c);
  }
}

TEST_F(OutputTest, ParticlesVtuOverwritesAndHandlesEmpty) {
  const fs::path file = dir_ / "particles.vtu";
  write_particles_vtu(file.string(), make_particles());
  ParticleData empty;
  write_particles_vtu(file.string(), empty);
  EXPECT_FALSE(has_tmp_files(dir_));
  const auto grid = read_vtu(file);
  ASSERT_NE(grid, nullptr);
  EXPECT_EQ(grid->GetNumberOfPoints(), 0);
  EXPECT_EQ(grid->GetNumberOfCells(), 0);
}

// A frame written in pieces (one per process of a distributed run) and its summary file read
// by VTK's parallel readers as one dataset: every piece's points and arrays, in piece order.
TEST_F(OutputTest, PiecesAndSummaryReadAsOneDataset) {
  const ParticleData p = make_particles();  // 5 owned (and a ghost, not written)
  ParticleData q;
  q.add(1234567890123LL, {0.5, 0.25, 0.125}, 2e-3, 7800.0, 3, {}, {});
  write_particles_vtu((dir_ / "particles_p0_000002.vtu").string(), p);
  write_particles_vtu((dir_ / "particles_p1_000002.vtu").string(), q);
  write_particles_pvtu((dir_ / "particles_000002.pvtu").string(), {"particles_p0_000002.vtu", "particles_p1_000002.vtu"});
  const auto grid = read_vtk<vtkXMLPUnstructuredGridReader>(dir_ / "particles_000002.pvtu");
  ASSERT_EQ(grid->GetNumberOfPoints(), 6);
  ASSERT_EQ(grid->GetNumberOfCells(), 6);
  vtkPointData* pd = grid->GetPointData();
  for (const char* name : {"id", "radius", "velocity", "angular_velocity", "force", "material"})
    EXPECT_NE(pd->GetArray(name), nullptr) << name;
  EXPECT_EQ(pd->GetArray("id")->GetVariantValue(5).ToTypeInt64(), 1234567890123LL);
  EXPECT_EQ(pd->GetArray("radius")->GetTuple1(5), 2e-3);
  EXPECT_EQ(pd->GetArray("material")->GetTuple1(5), 3.0);
  EXPECT_EQ(grid->GetPoint(5)[2], 0.125);
  EXPECT_EQ(grid->GetPoint(0)[0], p.x[0]);

  const std::vector<ContactForceRecord> a = {{{0, 0, 0}, {1e-3, 0, 0}, {-12.5, 0, 0}, {0, 0.3, -0.4}}};
  const std::vector<ContactForceRecord> b = {{{1, 2, 3}, {1, 2, 3.002}, {0, 0, 4}, {0, 0, 0}},
                                             {{1, 1, 1}, {1, 1, 1.001}, {3, 0, 4}, {0, 0, 0}}};
  write_contacts_vtp((dir_ / "contacts_p0_000002.vtp").string(), a);
  write_contacts_vtp((dir_ / "contacts_p1_000002.vtp").string(), b);
  write_contacts_pvtp((dir_ / "contacts_000002.pvtp").string(), {"contacts_p0_000002.vtp", "contacts_p1_000002.vtp"});
  const auto poly = read_vtk<vtkXMLPPolyDataReader>(dir_ / "contacts_000002.pvtp");
  ASSERT_EQ(poly->GetNumberOfCells(), 3);
  ASSERT_EQ(poly->GetNumberOfPoints(), 6);
  vtkDataArray* fn = poly->GetCellData()->GetArray("normal_force_magnitude");
  ASSERT_NE(fn, nullptr);
  EXPECT_EQ(fn->GetTuple1(0), 12.5);
  EXPECT_EQ(fn->GetTuple1(1), 4.0);
  EXPECT_EQ(fn->GetTuple1(2), 5.0);
  EXPECT_NE(poly->GetCellData()->GetArray("tangential_force"), nullptr);
  EXPECT_FALSE(has_tmp_files(dir_));
}

TEST_F(OutputTest, ContactsVtpRoundTrip) {
  const std::vector<ContactForceRecord> contacts = {
      {{0.0, 0.0, 0.0}, {1e-3, 0.0, 0.0}, {-12.5, 0.0, 0.0}, {0.0, 0.3, -0.4}},
      {{0.1, 0.2, 0.3}, {0.1, 0.2, 0.3 + 2e-3}, {0.0, 0.0, 1.0 / 3.0}, {0.0, 0.0, 0.0}},
      {{-1.0, 5.0, 2.0}, {-1.0 + 1e-4, 5.0 - 1e-4, 2.0}, {3.0, 4.0, 12.0}, {1e-9, -2e-9, 0.0}},
  };
  const auto poly = read_vtp(written("contacts.vtp", [&](const std::string& f) { write_contacts_vtp(f, contacts); }));
  ASSERT_NE(poly, nullptr);
  const std::size_t n = contacts.size();
  ASSERT_EQ(poly->GetNumberOfPoints(), static_cast<vtkIdType>(2 * n));
  ASSERT_EQ(poly->GetNumberOfLines(), static_cast<vtkIdType>(n));
  EXPECT_EQ(poly->GetNumberOfPolys(), 0);
  EXPECT_EQ(poly->GetNumberOfVerts(), 0);
  ASSERT_EQ(poly->GetNumberOfCells(), static_cast<vtkIdType>(n));

  std::vector<Vec3> pts, fn, ft;
  std::vector<double> fn_mag, ft_mag;
  for (const auto& c : contacts) {
    pts.push_back(c.a);
    pts.push_back(c.b);
    fn.push_back(c.normal_force);
    ft.push_back(c.tangential_force);
    fn_mag.push_back(norm(c.normal_force));
    ft_mag.push_back(norm(c.tangential_force));
  }
  expect_array(poly->GetPoints()->GetData(), "Points", VTK_DOUBLE, 3, flatten(pts));
  vtkCellData* cd = poly->GetCellData();
  expect_array(cd->GetArray("normal_force"), "normal_force", VTK_DOUBLE, 3, flatten(fn));
  expect_array(cd->GetArray("tangential_force"), "tangential_force", VTK_DOUBLE, 3, flatten(ft));
  expect_array(cd->GetArray("normal_force_magnitude"), "normal_force_magnitude", VTK_DOUBLE, 1,
               fn_mag);
  expect_array(cd->GetArray("tangential_force_magnitude"), "tangential_force_magnitude", VTK_DOUBLE,
               1, ft_mag);
  EXPECT_DOUBLE_EQ(fn_mag[2], 13.0);  // |(3, 4, 12)|

  for (vtkIdType c = 0; c < poly->GetNumberOfCells(); ++c) {
    EXPECT_EQ(poly->GetCellType(c), VTK_LINE);
    vtkNew<vtkIdList> ids;
    poly->GetCellPoints(c, ids);
    ASSERT_EQ(ids->GetNumberOfIds(), 2);
    EXPECT_EQ(ids->GetId(0), 2 * c);
    EXPECT_EQ(ids->GetId(1), 2 * c + 1);
  }
}

TEST_F(OutputTest, ContactsVtpEmpty) {
  const fs::path file = dir_ / "contacts.vtp";
  write_contacts_vtp(file.string(), {});
  const auto poly = read_vtp(file);
  ASSERT_NE(poly, nullptr);
  EXPECT_EQ(poly->GetNumberOfPoints(), 0);
  EXPECT_EQ(poly->GetNumberOfCells(), 0);
}

// Unit square in z = 0 (two triangles, normals +z) and a slanted triangle.
TriangleMesh make_mesh() {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 2}, {0.5, 3, 1}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}, {1, 5, 4}};
  return m;
}

TEST_F(OutputTest, MeshVtpRoundTrip) {
  const TriangleMesh mesh = make_mesh();
  const std::vector<Vec3> forces = {{0.5, -1.0, 8.0}, {0.0, 0.0, -3.0}, {1.0, 2.0, 3.0}};
  const auto poly = read_vtp(written("mesh.vtp", [&](const std::string& f) { write_mesh_vtp(f, mesh, forces); }));
  ASSERT_NE(poly, nullptr);
  ASSERT_EQ(poly->GetNumberOfPoints(), static_cast<vtkIdType>(mesh.vertices.size()));
  ASSERT_EQ(poly->GetNumberOfPolys(), static_cast<vtkIdType>(mesh.n_triangles()));
  ASSERT_EQ(poly->GetNumberOfCells(), static_cast<vtkIdType>(mesh.n_triangles()));
  expect_array(poly->GetPoints()->GetData(), "Points", VTK_DOUBLE, 3, flatten(mesh.vertices));

  std::vector<double> pressure;
  for (std::size_t t = 0; t < mesh.n_triangles(); ++t) {
    // Normal and area computed here independently of TriangleMesh.
    const Vec3 a = mesh.vertex(t, 0), b = mesh.vertex(t, 1), c = mesh.vertex(t, 2);
    const Vec3 n2 = cross(b - a, c - a);
    const double area = 0.5 * norm(n2);
    pressure.push_back(dot(forces[t], n2 / norm(n2)) / area);
  }
  EXPECT_DOUBLE_EQ(pressure[0], 16.0);  // 8 N on 0.5 m2, along +z
  EXPECT_DOUBLE_EQ(pressure[1], -6.0);

  vtkCellData* cd = poly->GetCellData();
  expect_array(cd->GetArray("force"), "force", VTK_DOUBLE, 3, flatten(forces));
  vtkDataArray* pa = cd->GetArray("pressure");
  ASSERT_NE(pa, nullptr);
  ASSERT_EQ(pa->GetNumberOfTuples(), 3);
  ASSERT_EQ(pa->GetNumberOfComponents(), 1);
  for (vtkIdType t = 0; t < 3; ++t) {
    EXPECT_NEAR(pa->GetComponent(t, 0), pressure[t], 1e-14 * std::abs(pressure[t])) << t;
  }

  for (vtkIdType t = 0; t < poly->GetNumberOfCells(); ++t) {
    EXPECT_EQ(poly->GetCellType(t), VTK_TRIANGLE);
    vtkNew<vtkIdList> ids;
    poly->GetCellPoints(t, ids);
    ASSERT_EQ(ids->GetNumberOfIds(), 3);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(ids->GetId(k), mesh.triangles[t][k]);
  }
}

TEST_F(OutputTest, MeshVtpWithoutForcesWritesZeros) {
  const TriangleMesh mesh = make_mesh();
  const fs::path file = dir_ / "mesh.vtp";
  write_mesh_vtp(file.string(), mesh, {});
  const auto poly = read_vtp(file);
  ASSERT_NE(poly, nullptr);
  ASSERT_EQ(poly->GetNumberOfPolys(), 3);
  vtkCellData* cd = poly->GetCellData();
  expect_array(cd->GetArray("force"), "force", VTK_DOUBLE, 3, std::vector<double>(9, 0.0));
  expect_array(cd->GetArray("pressure"), "pressure", VTK_DOUBLE, 1, std::vector<double>(3, 0.0));
}

TEST_F(OutputTest, MeshVtpRejectsWrongForceCount) {
  const TriangleMesh mesh = make_mesh();
  EXPECT_THROW(write_mesh_vtp((dir_ / "mesh.vtp").string(), mesh, {{1, 2, 3}}),
               std::invalid_argument);
  EXPECT_FALSE(fs::exists(dir_ / "mesh.vtp"));
}

TEST_F(OutputTest, PvdSeriesListsEveryDataset) {
  const fs::path pvd = dir_ / "series.pvd";
  PvdSeries series(pvd.string());
  const std::vector<double> times = {0.0, 1.0 / 3.0, 2.5e-7 + 0.1};
  const std::vector<std::string> files = {"particles_0.vtu", "contacts_1.vtp", "mesh & wall.vtp"};
  const ParticleData particles = make_particles();
  write_particles_vtu((dir_ / files[0]).string(), particles);
  series.add(times[0], files[0]);
  // Valid after each add, so an interrupted run leaves a usable collection.
  EXPECT_EQ(read_text(pvd).find("particles_0.vtu") != std::string::npos, true);
  write_contacts_vtp((dir_ / files[1]).string(), {{{0, 0, 0}, {1, 0, 0}, {1, 0, 0}, {0, 1, 0}}});
  series.add(times[1], files[1]);
  write_mesh_vtp((dir_ / files[2]).string(), make_mesh(), {});
  series.add(times[2], files[2], 1);
  EXPECT_FALSE(has_tmp_files(dir_));

  const std::string text = read_text(pvd);
  std::size_t n_datasets = 0;
  for (std::size_t pos = text.find("<DataSet"); pos != std::string::npos;
       pos = text.find("<DataSet", pos + 1)) {
    ++n_datasets;
  }
  EXPECT_EQ(n_datasets, 3u);
  std::size_t n_groups = 0;
  for (std::size_t pos = text.find(" group=\"\" "); pos != std::string::npos;
       pos = text.find(" group=\"\" ", pos + 1)) {
    ++n_groups;
  }
  EXPECT_EQ(n_groups, 3u);

  vtkNew<vtkXMLDataParser> parser;
  parser->SetFileName(pvd.string().c_str());
  ASSERT_EQ(parser->Parse(), 1);
  vtkXMLDataElement* root = parser->GetRootElement();
  ASSERT_NE(root, nullptr);
  EXPECT_STREQ(root->GetName(), "VTKFile");
  EXPECT_STREQ(root->GetAttribute("type"), "Collection");
  vtkXMLDataElement* collection = root->FindNestedElementWithName("Collection");
  ASSERT_NE(collection, nullptr);
  ASSERT_EQ(collection->GetNumberOfNestedElements(), 3);
  for (int i = 0; i < 3; ++i) {
    vtkXMLDataElement* ds = collection->GetNestedElement(i);
    EXPECT_STREQ(ds->GetName(), "DataSet");
    ASSERT_NE(ds->GetAttribute("timestep"), nullptr);
    // Written with 17 significant digits: the time round-trips exactly.
    EXPECT_EQ(std::strtod(ds->GetAttribute("timestep"), nullptr), times[i]) << i;
    const char* group = ds->GetAttribute("group");  // VTK's parser drops empty values
    EXPECT_TRUE(group == nullptr || *group == '\0') << group;
    EXPECT_STREQ(ds->GetAttribute("part"), i == 2 ? "1" : "0");
    ASSERT_NE(ds->GetAttribute("file"), nullptr);
    EXPECT_EQ(std::string(ds->GetAttribute("file")), files[i]);

    const fs::path data = dir_ / ds->GetAttribute("file");
    if (data.extension() == ".vtu") {
      const auto grid = read_vtu(data);
      ASSERT_NE(grid, nullptr);
      EXPECT_EQ(grid->GetNumberOfPoints(), static_cast<vtkIdType>(particles.n_owned()));
    } else {
      const auto poly = read_vtp(data);
      ASSERT_NE(poly, nullptr);
      EXPECT_EQ(poly->GetNumberOfCells(), i == 1 ? 1 : 3);
    }
  }
}

TEST_F(OutputTest, WritersThrowInputErrorNamingThePath) {
  const std::string missing = (dir_ / "no_such_folder" / "out").string();
  auto expect_input_error = [](const std::string& path, auto&& write) {
    try {
      write();
      ADD_FAILURE() << "no exception for " << path;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  };
  const std::string vtu = missing + ".vtu", vtp = missing + ".vtp", pvd = missing + ".pvd",
                    csv = missing + ".csv";
  expect_input_error(vtu, [&] { write_particles_vtu(vtu, make_particles()); });
  expect_input_error(vtp, [&] { write_contacts_vtp(vtp, {}); });
  expect_input_error(vtp, [&] { write_mesh_vtp(vtp, make_mesh(), {}); });
  expect_input_error(pvd, [&] {
    PvdSeries series(pvd);
    series.add(0.0, "a.vtu");
  });
  expect_input_error(csv, [&] { CsvWriter w(csv, {"time_s"}); });
  EXPECT_FALSE(fs::exists(dir_ / "no_such_folder"));
}

TEST_F(OutputTest, CsvHeaderAndValues) {
  const fs::path file = dir_ / "log.csv";
  const std::vector<std::string> columns = {"time_s", "force_N", "energy_J"};
  std::vector<std::vector<double>> rows;
  for (int i = 0; i < 250; ++i) {
    rows.push_back({1e-6 * i, -9.81 * (i + 1) / 3.0, 1.0 / (i + 7.0) * 1e12});
  }
  {
    CsvWriter w(file.string(), columns);
    for (int i = 0; i < 150; ++i) w.row(rows[i]);
    // At least every 100 rows reach the file without an explicit flush.
    const auto partial = read_lines(file);
    EXPECT_GE(partial.size(), 101u);
    EXPECT_LE(partial.size(), 151u);
    for (int i = 150; i < 200; ++i) w.row(rows[i]);
    w.flush();
    EXPECT_EQ(read_lines(file).size(), 201u);
    for (int i = 200; i < 250; ++i) w.row(rows[i]);
  }  // the destructor writes the rest

  const auto lines = read_lines(file);
  ASSERT_EQ(lines.size(), 251u);
  EXPECT_EQ(lines[0], "time_s,force_N,energy_J");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto values = split_doubles(lines[i + 1]);
    ASSERT_EQ(values.size(), 3u) << lines[i + 1];
    for (int k = 0; k < 3; ++k) {
      // %.10g: ten significant digits.
      EXPECT_NEAR(values[k], rows[i][k], 5e-10 * std::abs(rows[i][k])) << lines[i + 1];
    }
  }
  EXPECT_EQ(lines[1], "0,-3.27,1.428571429e+11");
  EXPECT_EQ(lines[2], "1e-06,-6.54,1.25e+11");
}

TEST_F(OutputTest, CsvRejectsMismatchedRow) {
  const fs::path file = dir_ / "log.csv";
  {
    CsvWriter w(file.string(), {"time_s", "x_m"});
    w.row({0.5, 2.0});
    EXPECT_THROW(w.row({1.0}), std::invalid_argument);
    EXPECT_THROW(w.row({1.0, 2.0, 3.0}), std::invalid_argument);
    w.row({1.5, -2.0});
  }
  const auto lines = read_lines(file);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0], "time_s,x_m");
  EXPECT_EQ(lines[1], "0.5,2");
  EXPECT_EQ(lines[2], "1.5,-2");
  EXPECT_THROW(CsvWriter((dir_ / "bad.csv").string(), {"a,b"}), std::invalid_argument);
  EXPECT_THROW(CsvWriter((dir_ / "none.csv").string(), {}), std::invalid_argument);
}

}  // namespace
}  // namespace dem
