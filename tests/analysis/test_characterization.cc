// Particle characterisation (Kittu, Chapter 5 and Appendix A): shape descriptors against
// Tables A.5-A.11 and 5.1, the Hertz / Greenwood-Tripp numbers of Figs. 5.15-5.18 and the
// statistics of Table 5.4, the Hertz fit, and the load-displacement CSV reader.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "analysis/characterization.h"
#include "analysis/csv_fields.h"
#include "tests/support/temp_dir.h"

namespace fs = std::filesystem;
using namespace analysis;

namespace {

constexpr double kPi = 3.14159265358979323846;
const std::string kData = std::string(GB_SOURCE_DIR) + "/data/characterization/";

// Rows of a shipped CSV as column name -> field text ("" for an empty field).
std::vector<std::map<std::string, std::string>> read_rows(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  std::vector<std::map<std::string, std::string>> rows;
  std::vector<std::string> header;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    std::vector<std::string_view> f;
    if (!csv::data_fields(line, ++line_no, f)) continue;
    if (header.empty()) {
      header.assign(f.begin(), f.end());
      continue;
    }
    std::map<std::string, std::string> row;
    for (std::size_t c = 0; c < header.size() && c < f.size(); ++c)
      row[header[c]] = std::string(f[c]);
    rows.push_back(row);
  }
  return rows;
}

double num(const std::map<std::string, std::string>& row, const std::string& col) {
  double v = 0.0;
  EXPECT_TRUE(csv::parse_double(row.at(col), v)) << col << " = '" << row.at(col) << "'";
  return v;
}

// |computed - printed| within half a unit of the printed last digit (plus round-off).
void expect_rounds_to(double computed, double printed, double unit, const std::string& what) {
  EXPECT_LE(std::fabs(computed - printed), 0.5 * unit + 1e-9)
      << what << ": computed " << computed << ", printed " << printed;
}

// Platen approach of the two contacts in series: N = K ((d - dp) / 2)^1.5.
LoadCurve hertz_curve(double k, double dp, double d_max, int n) {
  LoadCurve c;
  for (int i = 0; i <= n; ++i) {
    const double d = d_max * i / n;
    const double x = (d - dp) / 2.0;
    c.displacement_mm.push_back(d);
    c.load_N.push_back(x > 0.0 ? k * std::pow(x, 1.5) : 0.0);
  }
  return c;
}

CompressionSetup specimen1_setup() {
  CompressionSetup s;  // Fig. 5.15 specimen 1; platen steel 200 GPa with nu 0.27 (Ch. 5)
  s.diameter_mm = 11.98;
  s.rms_f_mm = 0.002;
  s.poisson_ratio = 0.27;
  s.platen_modulus_MPa = 200000.0;
  s.platen_poisson_ratio = 0.27;
  s.contacts = 2;
  return s;
}

class CharTempDir : public gb_test::TempDirTest {
 protected:
  CharTempDir() : TempDirTest("characterization_tests") {}
};

}  // namespace

// ------------------------------------------------------------------------------------------
// Shape descriptors

// Every row of Tables A.5-A.11 from its three diameters: aspect ratio, true sphericity,
// cross-section areas and circularities within the tables' rounding (2 decimals); the
// perimeters within 0.01 mm (the tables do not say which ellipse formula they used;
// Ramanujan's differs by at most 0.006 mm from the printed values).
TEST(ShapeDescriptors, ReproduceAppendixATables) {
  const auto printed = read_rows(kData + "shape_tables.csv");
  const auto measured = read_shape_table(kData + "shape_tables.csv");
  ASSERT_EQ(measured.size(), 70u);  // 7 tables x 10 particles
  ASSERT_EQ(printed.size(), measured.size());
  const char* area_col[3] = {"area_12_mm2", "area_13_mm2", "area_23_mm2"};
  const char* perim_col[3] = {"perimeter_12_mm", "perimeter_13_mm", "perimeter_23_mm"};
  const char* circ_col[3] = {"circularity_12", "circularity_13", "circularity_23"};
  for (std::size_t i = 0; i < measured.size(); ++i) {
    const auto& m = measured[i];
    const std::string id = "Table " + m.table + " row " + std::to_string(m.specimen);
    const ShapeDescriptors s = shape_descriptors(m.d_mm[0], m.d_mm[1], m.d_mm[2]);
    expect_rounds_to(s.aspect_ratio, num(printed[i], "aspect_ratio"), 0.01, id + " AR");
    expect_rounds_to(s.sphericity, num(printed[i], "sphericity"), 0.01, id + " sphericity");
    for (int k = 0; k < 3; ++k) {
      expect_rounds_to(s.area_mm2[k], num(printed[i], area_col[k]), 0.01, id + " " + area_col[k]);
      EXPECT_NEAR(s.perimeter_mm[k], num(printed[i], perim_col[k]), 0.01)
          << id << " " << perim_col[k];
      expect_rounds_to(s.circularity[k], num(printed[i], circ_col[k]), 0.01,
                       id + " " + circ_col[k]);
    }
    expect_rounds_to(s.circularity_mean, num(printed[i], "circularity_mean"), 0.01, id + " C");
  }
}

// The summary rows of Tables A.5-A.11 (min / max diameter, averages to 2 decimals) and
// Table 5.1 (averages to 3 decimals) from the same diameters.
TEST(ShapeDescriptors, ReproduceTableSummariesAndTable51) {
  const auto measured = read_shape_table(kData + "shape_tables.csv");
  const auto summary = read_rows(kData + "shape_summary.csv");
  ASSERT_EQ(summary.size(), 7u);
  for (const auto& row : summary) {
    const std::string table = row.at("table");
    double d_min = 1e300, d_max = 0.0, ar = 0.0, psi = 0.0, circ = 0.0;
    int n = 0;
    for (const auto& m : measured) {
      if (m.table != table) continue;
      const ShapeDescriptors s = shape_descriptors(m.d_mm[0], m.d_mm[1], m.d_mm[2]);
      d_min = std::min({d_min, m.d_mm[0], m.d_mm[1], m.d_mm[2]});
      d_max = std::max({d_max, m.d_mm[0], m.d_mm[1], m.d_mm[2]});
      ar += s.aspect_ratio;
      psi += s.sphericity;
      circ += s.circularity_mean;
      ++n;
    }
    ASSERT_EQ(n, 10) << table;
    ar /= n, psi /= n, circ /= n;
    EXPECT_DOUBLE_EQ(d_min, num(row, "d_min_mm")) << table;
    EXPECT_DOUBLE_EQ(d_max, num(row, "d_max_mm")) << table;
    expect_rounds_to(ar, num(row, "aspect_ratio_avg"), 0.01, table + " mean AR");
    expect_rounds_to(psi, num(row, "sphericity_avg"), 0.01, table + " mean sphericity");
    expect_rounds_to(circ, num(row, "circularity_avg"), 0.01, table + " mean circularity");
    if (row.at("t51_aspect_ratio").empty()) continue;  // Table 5.1 has no 12 mm row
    EXPECT_DOUBLE_EQ(d_min, num(row, "t51_d_min_mm")) << table;
    EXPECT_DOUBLE_EQ(d_max, num(row, "t51_d_max_mm")) << table;
    EXPECT_EQ(n, static_cast<int>(num(row, "t51_particles"))) << table;
    expect_rounds_to(ar, num(row, "t51_aspect_ratio"), 0.001, table + " Table 5.1 AR");
    expect_rounds_to(psi, num(row, "t51_sphericity"), 0.001, table + " Table 5.1 sphericity");
    expect_rounds_to(circ, num(row, "t51_circularity"), 0.001, table + " Table 5.1 circularity");
  }
}

// C = 4 pi A / P^2 is 1 for a circle whatever its size; the printed 4 pi A / P would grow
// with the diameter (it equals pi d for a circle).
TEST(ShapeDescriptors, CircularityIsDimensionless) {
  for (double d : {1.0, 4.0, 12.0}) {
    EXPECT_NEAR(circularity(ellipse_area(d, d), ellipse_perimeter(d, d)), 1.0, 1e-14);
    EXPECT_NEAR(4.0 * kPi * ellipse_area(d, d) / ellipse_perimeter(d, d), kPi * d, 1e-12);
  }
  EXPECT_NEAR(true_sphericity(5.0, 5.0, 5.0), 1.0, 1e-14);
  EXPECT_NEAR(aspect_ratio({4.0, 5.0, 4.5}), 0.8, 1e-15);
  // An ellipse 2:1: Ramanujan's perimeter is within 1e-4 of the exact 4.8442 (a = 1, b = 0.5).
  EXPECT_NEAR(ellipse_perimeter(2.0, 1.0), 4.84422, 1e-4);
  EXPECT_LT(circularity(ellipse_area(2.0, 1.0), ellipse_perimeter(2.0, 1.0)), 0.9);
  EXPECT_THROW(aspect_ratio({4.0, -1.0}), InputError);
}

// ------------------------------------------------------------------------------------------
// Hertz / Greenwood-Tripp numbers of the dissertation

// The tables beside Figs. 5.15-5.18 (specimens 1-9): E* with squared Poisson ratios and the
// platen's nu = 0.27, R = d/2, the Hertzian constant 4/3 R^0.5 E* and N_GT of Eq. 2.12 within
// 0.5 %; the predicted plastic displacement of Eq. 2.13 (with E*) to its printed 3 decimals.
TEST(HertzNumbers, ReproduceFigures515To518) {
  const auto rows = read_rows(kData + "compression_gypsum.csv");
  ASSERT_EQ(rows.size(), 10u);
  int checked = 0;
  for (const auto& row : rows) {
    if (row.at("hertz_constant_MPa_mm-0.5").empty()) continue;  // specimen 10: no figure table
    const std::string id = "specimen " + row.at("specimen");
    const double d = num(row, "d_mm"), E = num(row, "youngs_modulus_MPa");
    const double R = 0.5 * d;
    const double e_star = effective_modulus(E, num(row, "poisson_ratio"), 200000.0, 0.27);
    EXPECT_NEAR(R, num(row, "relative_radius_mm"), 1e-9) << id;
    EXPECT_NEAR(e_star / num(row, "e_star_MPa"), 1.0, 0.005) << id << " E*";
    EXPECT_NEAR(hertz_constant(R, e_star) / num(row, "hertz_constant_MPa_mm-0.5"), 1.0, 0.005)
        << id << " Hertzian constant";
    EXPECT_NEAR(greenwood_tripp_threshold(num(row, "rms_f_mm"), e_star, R) / num(row, "n_gt_N"),
                1.0, 0.005)
        << id << " N_GT";
    expect_rounds_to(plastic_displacement(R, num(row, "hardness_MPa"), e_star),
                     num(row, "plastic_displacement_predicted_mm"), 0.001,
                     id + " delta_p predicted");
    EXPECT_NEAR(youngs_modulus_from_effective(e_star, 0.27, 200000.0, 0.27), E, 1e-9 * E) << id;
    ++checked;
  }
  EXPECT_EQ(checked, 9);
  // Specimen 1 as quoted: E* 2558 MPa, K 8346, N_GT 79.18 N.
  const double e1 = effective_modulus(2400.0, 0.27, 200000.0, 0.27);
  EXPECT_NEAR(e1, 2558.0, 0.5);
  EXPECT_NEAR(hertz_constant(5.99, e1), 8346.0, 0.005 * 8346.0);
  EXPECT_NEAR(greenwood_tripp_threshold(0.002, e1, 5.99), 79.18, 0.005 * 79.18);
  EXPECT_THROW(youngs_modulus_from_effective(300000.0, 0.27, 200000.0, 0.27), InputError);
}

// Table 5.4 from the ten specimens of Table A.4: average, sample standard deviation and
// coefficient of variation of N_max, E, H and delta_pm to their printed digits, and the
// average (H/E)^2 (with the particle's E). The printed standard deviation (8.1E-04) and
// coefficient of variation (7.5E-04) of (H/E)^2 do not follow from the table (3.3E-04 and
// 0.43 do); see docs/characterization.md.
TEST(HertzNumbers, ReproduceTable54) {
  const auto rows = read_rows(kData + "compression_gypsum.csv");
  std::vector<double> n_max, e, h, dp, he2;
  for (const auto& row : rows) {
    n_max.push_back(num(row, "crushing_load_N"));
    e.push_back(num(row, "youngs_modulus_MPa"));
    h.push_back(num(row, "hardness_MPa"));
    dp.push_back(num(row, "plastic_displacement_mm"));
    he2.push_back(std::pow(h.back() / e.back(), 2));
  }
  ASSERT_EQ(n_max.size(), 10u);
  struct Printed {
    const std::vector<double>* v;
    double mean, mean_unit, sd, sd_unit, cv;
    const char* name;
  };
  const Printed table[] = {{&n_max, 1853, 1, 242, 1, 0.13, "N_max"},
                           {&e, 2900, 1, 356, 1, 0.12, "E"},
                           {&h, 80, 1, 20, 1, 0.25, "H"},
                           {&dp, 0.023, 0.001, 0.010, 0.001, 0.43, "delta_pm"}};
  for (const Printed& p : table) {
    const Statistics s = sample_statistics(*p.v);
    expect_rounds_to(s.mean, p.mean, p.mean_unit, std::string(p.name) + " average");
    expect_rounds_to(s.standard_deviation, p.sd, p.sd_unit, std::string(p.name) + " sd");
    expect_rounds_to(s.coefficient_of_variation, p.cv, 0.01, std::string(p.name) + " cv");
  }
  expect_rounds_to(sample_statistics(he2).mean, 7.8e-4, 0.1e-4, "(H/E)^2 average");
  // Chapter 5 text: the largest (H/E)^2 is 1.4E-03.
  expect_rounds_to(*std::max_element(he2.begin(), he2.end()), 1.4e-3, 0.1e-3, "(H/E)^2 max");
}

// ------------------------------------------------------------------------------------------
// The fit

// A noise-free Hertz curve of specimen 1 with a plastic offset: the fit returns E, the offset,
// N_GT and the hardness of Eq. 2.13.
TEST(HertzFit, RecoversExactCurve) {
  const CompressionSetup s = specimen1_setup();
  const double e_star = effective_modulus(2400.0, 0.27, 200000.0, 0.27);
  const double k = hertz_constant(5.99, e_star);
  const double dp = 0.03;
  const HertzFit f = fit_hertz(hertz_curve(k, dp, 0.8, 400), s);
  EXPECT_NEAR(f.youngs_modulus_MPa, 2400.0, 1e-6 * 2400.0);
  EXPECT_NEAR(f.e_star_MPa, e_star, 1e-6 * e_star);
  EXPECT_NEAR(f.hertz_constant, k, 1e-6 * k);
  EXPECT_NEAR(f.plastic_offset_mm, dp, 1e-8);
  EXPECT_NEAR(f.delta_pm_mm, dp / 2, 1e-8);
  EXPECT_NEAR(f.n_gt_N, greenwood_tripp_threshold(0.002, e_star, 5.99), 1e-6);
  EXPECT_NEAR(plastic_displacement(5.99, f.hardness_MPa, f.e_star_MPa), dp / 2, 1e-8);
  EXPECT_NEAR(f.h_over_e_squared, std::pow(f.hardness_MPa / 2400.0, 2), 1e-15);
  EXPECT_GT(f.r_squared, 1.0 - 1e-12);
  // Only samples above N_GT enter the fit.
  std::size_t above = 0;
  for (std::size_t i = 0; i < 401; ++i) above += hertz_load(f, 2, 0.8 * i / 400) > f.n_gt_N ? 1 : 0;
  EXPECT_NEAR(static_cast<double>(f.n_used), static_cast<double>(above), 1.0);
  // Read as the overlap of one contact, the same approach gives an E* 2^1.5 times lower.
  CompressionSetup one = s;
  one.contacts = 1;
  EXPECT_NEAR(fit_hertz(hertz_curve(k, dp, 0.8, 400), one).e_star_MPa, e_star / std::pow(2.0, 1.5),
              1e-6 * e_star);
}

// Below N_GT the load may follow any softer seating law: it is left out of the fit. With
// noise (sd 2 N, seeded) the modulus is still found within 1 %.
TEST(HertzFit, IgnoresSeatingBelowThresholdAndNoise) {
  const CompressionSetup s = specimen1_setup();
  const double e_star = effective_modulus(2400.0, 0.27, 200000.0, 0.27);
  LoadCurve c = hertz_curve(hertz_constant(5.99, e_star), 0.03, 0.8, 400);
  const double n_gt = greenwood_tripp_threshold(0.002, e_star, 5.99);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 2.0);
  for (std::size_t i = 0; i < c.load_N.size(); ++i) {
    if (c.load_N[i] < n_gt) c.load_N[i] = 0.3 * c.load_N[i];  // seating: much softer
    c.load_N[i] += noise(rng);
  }
  const HertzFit f = fit_hertz(c, s);
  EXPECT_NEAR(f.youngs_modulus_MPa / 2400.0, 1.0, 0.01);
  EXPECT_NEAR(f.plastic_offset_mm, 0.03, 0.002);
}

// The shipped synthetic example (scripts/synthetic_compression_curve.py, built from specimen 1
// of Fig. 5.15): the fit returns E within 2 % and the printed Hertzian constant and N_GT within
// 0.5 %; the crushing load is the largest sample.
TEST(HertzFit, ShippedSyntheticExample) {
  const LoadCurve c = read_load_curve_csv(kData + "synthetic_specimen1.csv");
  const HertzFit f = fit_hertz(c, specimen1_setup());
  EXPECT_NEAR(f.youngs_modulus_MPa / 2400.0, 1.0, 0.02);
  EXPECT_NEAR(f.hertz_constant / 8346.0, 1.0, 0.005);
  EXPECT_NEAR(f.n_gt_N / 79.18, 1.0, 0.005);
  EXPECT_NEAR(f.delta_pm_mm, 0.015, 0.001);
  EXPECT_NEAR(f.n_max_N, 1988.0, 10.0);  // peak sample of 1988 N with 2 N noise
}

TEST(HertzFit, RefusesBadInput) {
  CompressionSetup s = specimen1_setup();
  LoadCurve flat;
  for (int i = 0; i < 10; ++i) {
    flat.displacement_mm.push_back(0.01 * i);
    flat.load_N.push_back(1.0);  // never above N_GT
  }
  EXPECT_THROW(fit_hertz(flat, s), InputError);
  s.contacts = 3;
  EXPECT_THROW(fit_hertz(hertz_curve(8346.0, 0.0, 0.8, 100), s), InputError);
  s = specimen1_setup();
  s.diameter_mm = 0.0;
  EXPECT_THROW(fit_hertz(hertz_curve(8346.0, 0.0, 0.8, 100), s), InputError);
  EXPECT_THROW(sample_statistics({1.0}), InputError);
}

// ------------------------------------------------------------------------------------------
// The lab CSV reader

using LoadCurveCsv = CharTempDir;

TEST_F(LoadCurveCsv, ReadsColumnsInAnyOrder) {
  const std::string p =
      write("ok.csv", "# lab\ntime_s,load_N,displacement_mm\n0,0,0\n1,5.5,0.01\n\n2,9,0.01\n");
  const LoadCurve c = read_load_curve_csv(p);
  ASSERT_EQ(c.load_N.size(), 3u);
  EXPECT_DOUBLE_EQ(c.load_N[1], 5.5);
  EXPECT_DOUBLE_EQ(c.displacement_mm[2], 0.01);
}

// Each malformed file is refused with the file, the line and what is wrong.
TEST_F(LoadCurveCsv, MalformedFilesNameTheLine) {
  const struct {
    const char* name;
    const char* text;
    const char* message;
  } cases[] = {
      {"missing.csv", "displacement_mm,force\n0,0\n",
       "missing.csv: line 1: missing column 'load_N'"},
      {"text.csv", "displacement_mm,load_N\n0,0\n0.01,abc\n",
       "text.csv: line 3: column 'load_N': 'abc' is not a finite number"},
      {"back.csv", "displacement_mm,load_N\n0,0\n0.02,1\n0.01,2\n",
       "back.csv: line 4: column 'displacement_mm' decreases from 0.02 to 0.01"},
      {"short.csv", "displacement_mm,load_N\n0,0\n0.01\n",
       "short.csv: line 3: expected at least 2 fields"},
      {"empty.csv", "# nothing\n", "empty.csv"},
  };
  for (const auto& c : cases) {
    const std::string p = write(c.name, c.text);
    try {
      read_load_curve_csv(p);
      ADD_FAILURE() << c.name << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
    }
  }
  try {
    read_load_curve_csv((dir_ / "absent.csv").string());
    ADD_FAILURE() << "absent file accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("absent.csv: cannot open load-displacement file"),
              std::string::npos);
  }
}

TEST_F(LoadCurveCsv, ShapeTableErrorsNameTheLine) {
  const std::string p = write("shape.csv",
                              "table,material,nominal_diameter_mm,specimen,d1_mm,d2_mm,d3_mm\n"
                              "A.5,gypsum,4,1,4.19,4.16,4.12\nA.5,gypsum,4,2,4.2,-4,4.1\n");
  try {
    read_shape_table(p);
    ADD_FAILURE() << "negative diameter accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("shape.csv: line 3: column 'd2_mm'"), std::string::npos)
        << e.what();
  }
}
