// Thin circular plates under uniform pressure against Kirchhoff plate theory: centre
// deflection q a^4 / (64 D) (clamped) and (5 + nu) / (1 + nu) times that (simply supported),
// D = E h^3 / (12 (1 - nu^2)) (Timoshenko & Woinowsky-Krieger, Secs. 15-16).
//
// Plate: a = 50 mm, h = 1 mm (h / a = 0.02, where the Mindlin shear correction of the
// clamped plate, 8 / (3 kappa (1 - nu)) (h / a)^2, is 0.18 %), steel, q = 1 kPa, Q2 hexahedra,
// one layer through the thickness (cells 6 to 25 times wider than thick), three meshes with
// the in-plane cell size halved each time. The deflection is read at the mid-plane centre.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "fem/elastic_plate.h"

namespace {

constexpr double kRadius = 50e-3;
constexpr double kThickness = 1e-3;
constexpr double kPressure = 1e3;

struct Study {
  std::vector<double> cell, error;  // in-plane cell size, relative deflection error
};

Study run(fem::PlateSupport support, bool simply_supported, const std::vector<double>& cells) {
  const fem::ElasticMaterial steel = fem::ElasticMaterial::named("steel");
  const double exact =
      simply_supported
          ? fem::kirchhoff_simply_supported_deflection(kPressure, kRadius, kThickness,
                                                       steel.youngs_modulus, steel.poisson_ratio)
          : fem::kirchhoff_clamped_deflection(kPressure, kRadius, kThickness, steel.youngs_modulus,
                                              steel.poisson_ratio);
  Study s;
  for (const double h : cells) {
    fem::PlateMeshSpec spec;
    spec.plate.diameter = 2 * kRadius;
    spec.thickness = kThickness;
    spec.cell_size = h;
    spec.layers = 1;
    spec.degree = 2;
    fem::ElasticPlate plate(spec, steel, support, "kirchhoff");
    plate.solve_uniform_pressure(kPressure);
    const double w = -plate.displacement_at({0.0, 0.0, -0.5 * kThickness}).z;
    s.cell.push_back(h);
    s.error.push_back(std::fabs(w - exact) / exact);
    std::cout << (simply_supported ? "simply supported" : "clamped") << ": cell " << h * 1e3
              << " mm, " << plate.n_cells() << " cells, " << plate.n_dofs()
              << " dofs, w / w_Kirchhoff = " << w / exact << "\n";
  }
  return s;
}

void check(const Study& s, const std::string& name) {
  // Observed order between successive meshes: log(e_i / e_{i+1}) / log(h_i / h_{i+1}).
  for (std::size_t i = 0; i + 1 < s.error.size(); ++i) {
    const double order =
        std::log(s.error[i] / s.error[i + 1]) / std::log(s.cell[i] / s.cell[i + 1]);
    std::cout << name << ": error " << s.error[i] << " -> " << s.error[i + 1] << ", observed order "
              << order << "\n";
    ::testing::Test::RecordProperty(name + "_order_" + std::to_string(i), std::to_string(order));
    EXPECT_LT(s.error[i + 1], s.error[i]) << "the error must decrease under refinement";
    EXPECT_GT(order, 0.0);
  }
  ::testing::Test::RecordProperty(name + "_finest_error", std::to_string(s.error.back()));
  EXPECT_LT(s.error.back(), 0.03) << "finest mesh within 3 % of Kirchhoff";
}

}  // namespace

TEST(Kirchhoff, ClampedCircularPlate) {
  check(run(fem::PlateSupport::clamped_rim, false, {kRadius / 2, kRadius / 4, kRadius / 8}),
        "clamped");
}

TEST(Kirchhoff, SimplySupportedCircularPlate) {
  check(run(fem::PlateSupport::simple_rim, true, {kRadius, kRadius / 2, kRadius / 4}),
        "simply_supported");
}

TEST(Kirchhoff, FormulasMatchTheTextbook) {
  // D = 200e9 * 1e-9 / (12 * 0.91) = 18.315 N m; w = 1e3 * 0.05^4 / (64 D) = 5.3318e-6 m.
  const double D = 200e9 * 1e-9 / (12.0 * (1.0 - 0.09));
  EXPECT_NEAR(fem::kirchhoff_clamped_deflection(1e3, 0.05, 1e-3, 200e9, 0.3),
              1e3 * std::pow(0.05, 4) / (64 * D), 1e-18);
  EXPECT_NEAR(fem::kirchhoff_simply_supported_deflection(1e3, 0.05, 1e-3, 200e9, 0.3) /
                  fem::kirchhoff_clamped_deflection(1e3, 0.05, 1e-3, 200e9, 0.3),
              5.3 / 1.3, 1e-14);
}
