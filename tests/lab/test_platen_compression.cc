// Virtual uniaxial compression (Kittu, Ch. 5): the DEM compresses one sphere between two
// platens; the Hertz / Greenwood-Tripp fit of the analysis library recovers the input E.
#include <gtest/gtest.h>

#include <cmath>

#include "analysis/characterization.h"
#include "dem/errors.h"
#include "lab/platen_compression.h"

namespace {

analysis::LoadCurve to_lab_units(const std::vector<dem::CompressionSample>& samples) {
  analysis::LoadCurve c;
  for (const auto& s : samples) {
    c.displacement_mm.push_back(s.approach_m * 1e3);
    c.load_N.push_back(s.load_N);
  }
  return c;
}

}  // namespace

// Specimen 1 of Fig. 5.15 (d 11.98 mm, E 2400 MPa, nu 0.27) between steel platens
// (200 GPa, nu 0.27) with a 0.01 mm gap on each side: the fit above N_GT (RMS_f 0.002 mm)
// returns E within 2 % (the acceptance) and the two gaps as the plastic offset.
TEST(PlatenCompression, FitRecoversYoungsModulus) {
  const dem::PlatenCompressionConfig cfg;  // the defaults are specimen 1 on steel
  const auto samples = dem::run_platen_compression(cfg);
  ASSERT_GT(samples.size(), 50u);
  EXPECT_NEAR(samples.back().approach_m, cfg.approach, 2.0 * cfg.speed * 1e-5);
  EXPECT_EQ(samples.front().load_N, 0.0);  // the gap: no contact at the start

  analysis::CompressionSetup setup;
  setup.diameter_mm = 2e3 * cfg.radius;
  setup.rms_f_mm = 0.002;
  setup.poisson_ratio = cfg.particle.poisson_ratio;
  setup.platen_modulus_MPa = cfg.platen.youngs_modulus * 1e-6;
  setup.platen_poisson_ratio = cfg.platen.poisson_ratio;
  setup.contacts = 2;
  const analysis::HertzFit fit = analysis::fit_hertz(to_lab_units(samples), setup);
  const double e_in = cfg.particle.youngs_modulus * 1e-6;
  EXPECT_NEAR(fit.youngs_modulus_MPa / e_in, 1.0, 0.02);
  EXPECT_NEAR(fit.plastic_offset_mm, 2e3 * cfg.gap, 1e-3);
  EXPECT_GT(fit.n_used, 20u);
}

TEST(PlatenCompression, RefusesBadConfig) {
  dem::PlatenCompressionConfig cfg;
  cfg.approach = 1e-6;  // less than the two gaps
  EXPECT_THROW(dem::run_platen_compression(cfg), dem::InputError);
  cfg = {};
  cfg.speed = 0.0;
  EXPECT_THROW(dem::run_platen_compression(cfg), dem::InputError);
}
