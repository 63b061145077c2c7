// Bad input: clear errors naming the parameter (std::invalid_argument) or the file
// (std::runtime_error).
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

#include <unistd.h>

#include "fem/elastic_plate.h"

namespace {

template <typename E, typename F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "(no exception)";
}

fem::PlateMeshSpec small() {
  fem::PlateMeshSpec s;
  s.plate.diameter = 20e-3;
  s.cell_size = 10e-3;
  s.degree = 1;
  return s;
}

void build(const fem::PlateMeshSpec& s, const fem::ElasticMaterial& m) {
  fem::ElasticPlate p(s, m, fem::PlateSupport::back_face_fixed, "bottom plate");
}

const fem::ElasticMaterial kSteel = fem::ElasticMaterial::named("steel");

}  // namespace

TEST(BadInput, ZeroThickness) {
  auto s = small();
  s.thickness = 0.0;
  const std::string m = message_of<std::invalid_argument>([&] { build(s, kSteel); });
  EXPECT_NE(m.find("bottom plate"), std::string::npos) << m;
  EXPECT_NE(m.find("thickness = 0"), std::string::npos) << m;
  EXPECT_NE(m.find("> 0"), std::string::npos) << m;
}

TEST(BadInput, LayersAndDegree) {
  auto s = small();
  s.layers = 0;
  EXPECT_NE(
      message_of<std::invalid_argument>([&] { build(s, kSteel); }).find("layers = 0 must be >= 1"),
      std::string::npos);
  s = small();
  s.degree = 3;
  EXPECT_NE(message_of<std::invalid_argument>([&] {
              build(s, kSteel);
            }).find("degree = 3 must be 1 or 2"),
            std::string::npos);
}

TEST(BadInput, PoissonRatioAndYoungsModulus) {
  fem::ElasticMaterial m = kSteel;
  m.poisson_ratio = 0.5;
  std::string msg = message_of<std::invalid_argument>([&] { build(small(), m); });
  EXPECT_NE(msg.find("bottom plate"), std::string::npos) << msg;
  EXPECT_NE(msg.find("Poisson ratio = 0.5 must be in (-1, 0.5)"), std::string::npos) << msg;
  m = kSteel;
  m.youngs_modulus = -1.0;
  msg = message_of<std::invalid_argument>([&] { build(small(), m); });
  EXPECT_NE(msg.find("Young's modulus = -1 Pa must be > 0"), std::string::npos) << msg;
  msg = message_of<std::invalid_argument>([] { fem::ElasticMaterial::named("granite"); });
  EXPECT_NE(msg.find("'granite' is unknown; allowed: rigid, steel"), std::string::npos) << msg;
  EXPECT_TRUE(fem::ElasticMaterial::named("rigid").rigid());
  EXPECT_FALSE(fem::ElasticMaterial::named("gypsum").rigid());
}

TEST(BadInput, PlateSpecErrorsAreForwarded) {
  auto s = small();
  s.plate.type = "Q7";
  const std::string m = message_of<std::invalid_argument>([&] { build(s, kSteel); });
  EXPECT_NE(m.find("bottom plate: plate type 'Q7' is unknown"), std::string::npos) << m;
}

TEST(BadInput, MissingMeshFile) {
  auto s = small();
  s.mesh_file = "/nonexistent/dir/plate_mesh.msh";
  const std::string m = message_of<std::runtime_error>([&] { build(s, kSteel); });
  EXPECT_NE(m.find("/nonexistent/dir/plate_mesh.msh"), std::string::npos) << m;
}

TEST(BadInput, MalformedMeshFile) {
  auto s = small();
  s.mesh_file = ::testing::TempDir() + "fem_garbage_" + std::to_string(getpid()) + ".msh";
  {
    std::ofstream out(s.mesh_file);
    out << "$MeshFormat\nthis is not a mesh\n";
  }
  const std::string m = message_of<std::runtime_error>([&] { build(s, kSteel); });
  EXPECT_NE(m.find(s.mesh_file), std::string::npos) << m;
  std::remove(s.mesh_file.c_str());
}

TEST(MeshFile, OneHexahedronFromAGmshFile) {
  // A 10 x 10 x 5 mm block as one hexahedron (MSH 2.2 ASCII): physical surface 1 is the top
  // z = 0, 2 the bottom z = -5 mm. With the bottom fixed and a uniform pressure p on the top,
  // the top's z displacement is bounded by the 1D laterally restrained value p t / M and the
  // free-lateral value p t / E; the support carries p * 1e-4 m^2 exactly.
  auto s = small();
  s.mesh_file = ::testing::TempDir() + "fem_block_" + std::to_string(getpid()) + ".msh";
  {
    std::ofstream out(s.mesh_file);
    out << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n8\n"
           "1 0 0 -0.005\n2 0.01 0 -0.005\n3 0.01 0.01 -0.005\n4 0 0.01 -0.005\n"
           "5 0 0 0\n6 0.01 0 0\n7 0.01 0.01 0\n8 0 0.01 0\n$EndNodes\n$Elements\n3\n"
           "1 3 2 2 2 1 4 3 2\n2 3 2 1 1 5 6 7 8\n3 5 2 3 3 1 2 3 4 5 6 7 8\n$EndElements\n";
  }
  s.degree = 2;
  fem::ElasticPlate plate(s, kSteel, fem::PlateSupport::back_face_fixed);
  EXPECT_EQ(plate.n_cells(), 1u);
  EXPECT_EQ(plate.surface().vertices.size(), 4u);
  const double p = 1e5;
  const auto& i = plate.solve_uniform_pressure(p);
  EXPECT_NEAR(i.reaction_force.z, p * 1e-4, 1e-10 * p * 1e-4);
  const double E = kSteel.youngs_modulus, nu = kSteel.poisson_ratio;
  const double M = E * (1 - nu) / ((1 + nu) * (1 - 2 * nu));
  const double w = -plate.displacement_at({0.005, 0.005, 0.0}).z;
  EXPECT_GT(w, p * 5e-3 / M);
  EXPECT_LT(w, p * 5e-3 / E);
  std::remove(s.mesh_file.c_str());
}
