// The one number formatter prints what printf prints in the C locale, for every precision
// its callers use, so that switching a writer to it leaves its bytes unchanged.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "io/number_format.h"

namespace {

std::string printf_g(double v, int digits) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string printf_f(double v, int decimals) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::vector<double> sample_values() {
  std::vector<double> v = {0.0, -0.0, 1.0, -1.0, 0.1, 0.05, -0.049999, 42.0, 78.04, 0.0963, 1e-300, 4.9e-324,
                           1e21, 123456789.0, 0.00012345, 2.5, 0.125, 9.9999999999, 1.0 / 3.0,
                           std::numeric_limits<double>::max(), std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity(), std::nan("")};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> mant(-10.0, 10.0);
  std::uniform_int_distribution<int> expo(-30, 30);
  for (int k = 0; k < 2000; ++k) v.push_back(mant(rng) * std::pow(10.0, expo(rng)));
  return v;
}

TEST(NumberFormat, GeneralFormEqualsPrintfAtEveryPrecisionInUse) {
  for (const int digits : {2, 3, 4, 6, 9, 10, 12, 17})
    for (const double v : sample_values()) EXPECT_EQ(dem::format_number(v, digits), printf_g(v, digits)) << v;
}

TEST(NumberFormat, FixedFormEqualsPrintf) {
  for (const int decimals : {0, 1, 3})
    for (const double v : sample_values())
      if (std::isfinite(v) && std::fabs(v) < 1e30) {
        EXPECT_EQ(dem::format_fixed(v, decimals), printf_f(v, decimals)) << v;
      }
  EXPECT_EQ(dem::format_fixed(std::numeric_limits<double>::max(), 1),
            printf_f(std::numeric_limits<double>::max(), 1));
}

TEST(NumberFormat, AppendsToTheEnd) {
  std::string s = "x=";
  dem::append_number(s, 0.1, 10);
  dem::append_number(s, 2.0, 3);
  EXPECT_EQ(s, "x=0.12");
}

TEST(NumberFormat, SeventeenDigitsRoundTrip) {
  for (const double v : sample_values())
    if (std::isfinite(v)) {
      EXPECT_EQ(std::strtod(dem::format_number(v, 17).c_str(), nullptr), v);
    }
}

// The progress lines' ETA (direct_shear's phases, diagnose's simulations): h:mm:ss.
TEST(NumberFormat, DurationsAsHoursMinutesSeconds) {
  EXPECT_EQ(dem::format_duration(0.0), "0:00:00");
  EXPECT_EQ(dem::format_duration(59.4), "0:00:59");
  EXPECT_EQ(dem::format_duration(59.6), "0:01:00");
  EXPECT_EQ(dem::format_duration(3723.0), "1:02:03");
  EXPECT_EQ(dem::format_duration(36000.0 + 600.0), "10:10:00");
  EXPECT_EQ(dem::format_duration(-5.0), "0:00:00");
}

}  // namespace
