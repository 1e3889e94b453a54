// The World Magnetic Model evaluator against NOAA's published WMM2025 test
// values (test/geomag/data/, provenance in config/wmm/README.md), the
// shipped coefficient file's parser and its error messages, and the date,
// validity-window and blackout rules of ResolveTrueNorth.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "geomag/apply_true_north.h"
#include "geomag/true_north.h"
#include "geomag/wmm_coefficients_file.h"
#include "geomag/world_magnetic_model.h"

namespace compassd {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

const std::string kCof = std::string(COMPASSD_SOURCE_DIR) + "/config/wmm/WMM2025.COF";

WmmCoefficients Shipped() {
  WmmCoefficients model;
  std::string error;
  EXPECT_TRUE(LoadWmmCoefficientsFile(kCof, &model, &error)) << error;
  return model;
}

std::string ReadText(const std::string& path) {
  std::ifstream file(path);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

std::vector<std::vector<double>> ReadCsv(const std::string& path) {
  std::ifstream file(path);
  EXPECT_TRUE(file) << path;
  std::string line;
  std::getline(file, line);  // header
  std::vector<std::vector<double>> rows;
  while (std::getline(file, line)) {
    if (line.empty()) continue;
    std::vector<double> row;
    std::stringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) row.push_back(std::stod(field));
    rows.push_back(row);
  }
  return rows;
}

double WrapDifferenceDeg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d < -180.0) d += 360.0;
  return d;
}

TEST(WmmCoefficientsFile, ShippedFileIsWmm2025) {
  const WmmCoefficients model = Shipped();
  EXPECT_EQ(model.epoch_year, 2025.0);
  EXPECT_STREQ(model.name.data(), "WMM-2025");
  EXPECT_STREQ(model.release_date.data(), "11/13/2024");
  EXPECT_EQ(model.valid_until_year(), 2030.0);
  EXPECT_EQ(model.g[1][0], -29351.8);
  EXPECT_EQ(model.h[1][1], 4545.4);
  EXPECT_EQ(model.g_dot[1][0], 12.0);
  EXPECT_EQ(model.h_dot[12][12], -0.1);
}

// Every row of NOAA's 100-point WMM2025 test file: declination and
// inclination printed to 0.01° (agreement within half a unit of the last
// printed digit, plus 1e-9 for the rounding of the print), X, Y, Z, H, F
// printed to 1e-6 nT there (agreement within 0.05 nT, the 0.1 nT precision
// of NOAA's report table).
TEST(WorldMagneticModel, MatchesNoaaWmm2025TestValues) {
  const WmmCoefficients model = Shipped();
  const auto rows = ReadCsv(std::string(COMPASSD_SOURCE_DIR) +
                            "/test/geomag/data/wmm2025_test_values.csv");
  ASSERT_EQ(rows.size(), 100u);
  double worst_decl = 0.0, worst_incl = 0.0, worst_nT = 0.0;
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 12u);
    const WmmField f = EvaluateWmm(model, r[2], r[3], r[1], r[0]);
    SCOPED_TRACE("row " + std::to_string(r[0]) + " h " + std::to_string(r[1]) + " km lat " +
                 std::to_string(r[2]) + " lon " + std::to_string(r[3]));
    const double d_decl = std::fabs(WrapDifferenceDeg(f.declination_deg, r[10]));
    const double d_incl = std::fabs(f.inclination_deg - r[9]);
    EXPECT_LE(d_decl, 0.005 + 1e-9) << f.declination_deg << " vs " << r[10];
    EXPECT_LE(d_incl, 0.005 + 1e-9) << f.inclination_deg << " vs " << r[9];
    const double d[5] = {f.north_nT - r[4], f.east_nT - r[5], f.down_nT - r[6],
                         f.horizontal_nT - r[7], f.total_nT - r[8]};
    for (const double x : d) {
      EXPECT_LE(std::fabs(x), 0.05);
      worst_nT = std::max(worst_nT, std::fabs(x));
    }
    worst_decl = std::max(worst_decl, d_decl);
    worst_incl = std::max(worst_incl, d_incl);
  }
  std::printf("WMM2025 100-point test values: worst |dD| %.5f deg, |dI| %.5f deg, "
              "|dX,dY,dZ,dH,dF| %.6f nT\n",
              worst_decl, worst_incl, worst_nT);
}

// The 12-row table of the WMM2025 report (X, Y, Z to 0.1 nT, I and D to
// 0.01°; F is derived from the printed X, Y, Z here).
TEST(WorldMagneticModel, MatchesWmm2025ReportTable) {
  const WmmCoefficients model = Shipped();
  const auto rows = ReadCsv(std::string(COMPASSD_SOURCE_DIR) +
                            "/test/geomag/data/wmm2025_report_test_values.csv");
  ASSERT_EQ(rows.size(), 12u);
  double worst_decl = 0.0, worst_incl = 0.0, worst_nT = 0.0, worst_f = 0.0;
  for (const auto& r : rows) {
    const WmmField f = EvaluateWmm(model, r[2], r[3], r[1], r[0]);
    const double d_decl = std::fabs(WrapDifferenceDeg(f.declination_deg, r[8]));
    const double d_incl = std::fabs(f.inclination_deg - r[7]);
    EXPECT_LE(d_decl, 0.005 + 1e-9);
    EXPECT_LE(d_incl, 0.005 + 1e-9);
    const double d[3] = {f.north_nT - r[4], f.east_nT - r[5], f.down_nT - r[6]};
    for (const double x : d) {
      EXPECT_LE(std::fabs(x), 0.05 + 1e-9);
      worst_nT = std::max(worst_nT, std::fabs(x));
    }
    const double printed_f = std::sqrt(r[4] * r[4] + r[5] * r[5] + r[6] * r[6]);
    EXPECT_LE(std::fabs(f.total_nT - printed_f), 0.1);
    worst_f = std::max(worst_f, std::fabs(f.total_nT - printed_f));
    worst_decl = std::max(worst_decl, d_decl);
    worst_incl = std::max(worst_incl, d_incl);
  }
  std::printf("WMM2025 report table (12 rows): worst |dD| %.5f deg, |dI| %.5f deg, "
              "|dX,dY,dZ| %.4f nT, |dF| %.4f nT\n",
              worst_decl, worst_incl, worst_nT, worst_f);
}

TEST(WorldMagneticModel, FiniteAtThePolesAndBlackoutNearTheMagneticPole) {
  const WmmCoefficients model = Shipped();
  for (const double lat : {90.0, -90.0}) {
    const WmmField f = EvaluateWmm(model, lat, 0.0, 0.0, 2026.0);
    EXPECT_TRUE(std::isfinite(f.declination_deg));
    EXPECT_TRUE(std::isfinite(f.total_nT));
  }
  // The 2025 north magnetic (dip) pole is near 85.8 N, 139 E (WMM2025 report).
  EXPECT_TRUE(EvaluateWmm(model, 85.8, 139.0, 0.0, 2025.0).blackout());
  EXPECT_FALSE(EvaluateWmm(model, 48.0, 11.0, 0.0, 2025.0).blackout());
}

TEST(WorldMagneticModel, DecimalYear) {
  EXPECT_EQ(DecimalYear(2025, 1, 1), 2025.0);
  EXPECT_DOUBLE_EQ(DecimalYear(2025, 7, 2), 2025.0 + 182.0 / 365.0);
  EXPECT_DOUBLE_EQ(DecimalYear(2028, 12, 31), 2028.0 + 365.0 / 366.0);
  EXPECT_LT(DecimalYear(2025, 2, 29), 0.0);
  EXPECT_GT(DecimalYear(2024, 2, 29), 0.0);
  EXPECT_LT(DecimalYear(2025, 13, 1), 0.0);
  EXPECT_LT(DecimalYear(2025, 4, 31), 0.0);
  EXPECT_DOUBLE_EQ(DecimalYearFromUnixSeconds(0.0), 1970.0);
  EXPECT_DOUBLE_EQ(DecimalYearFromUnixSeconds(1735689600.0), 2025.0);  // 2025-01-01T00:00Z
}

// ---- the parser's errors ------------------------------------------------

std::string ParseError(const std::string& text) {
  WmmCoefficients model;
  std::string error;
  EXPECT_FALSE(ParseWmmCoefficients(text, "t.cof", &model, &error));
  return error;
}

TEST(WmmCoefficientsFile, RejectsBrokenFilesNamingTheLine) {
  const std::string good = ReadText(kCof);
  // Truncated: line 50 onwards missing.
  size_t at = 0;
  for (int i = 0; i < 49; ++i) at = good.find('\n', at) + 1;
  EXPECT_THAT(ParseError(good.substr(0, at)), HasSubstr("missing"));
  EXPECT_THAT(ParseError(good.substr(0, at)), HasSubstr("truncated"));
  // No end marker.
  EXPECT_THAT(ParseError(good.substr(0, good.find("9999"))), HasSubstr("no end marker"));
  // A repeated pair.
  std::string repeated = good;
  repeated.replace(repeated.find("  2  0 "), 7, "  1  0 ");
  EXPECT_THAT(ParseError(repeated), StartsWith("t.cof:4: (n, m) = (1, 0) given twice"));
  // A non-number.
  std::string word = good;
  word.replace(word.find("-29351.8"), 8, "-29351.x");
  EXPECT_THAT(ParseError(word), StartsWith("t.cof:2: coefficient \"-29351.x\""));
  std::string nan = good;
  nan.replace(nan.find("-29351.8"), 8, "nan     ");
  EXPECT_THAT(ParseError(nan), StartsWith("t.cof:2: coefficient \"nan\""));
  EXPECT_THAT(ParseError(""), HasSubstr("empty file"));
  EXPECT_THAT(ParseError("2025.0 WMM-2025\n"), StartsWith("t.cof:1: expected the header"));
  EXPECT_THAT(ParseError(good + "1 0 1 1 1 1\n"), HasSubstr("after the end marker"));
  // Windows line ends are fine.
  std::string crlf;
  for (const char ch : good) {
    if (ch == '\n') crlf += '\r';
    crlf += ch;
  }
  WmmCoefficients model;
  std::string error;
  EXPECT_TRUE(ParseWmmCoefficients(crlf, "crlf", &model, &error)) << error;
  WmmCoefficients missing;
  EXPECT_FALSE(LoadWmmCoefficientsFile("/nonexistent/WMM.COF", &missing, &error));
  EXPECT_THAT(error, StartsWith("/nonexistent/WMM.COF: cannot open the WMM coefficient file: No "
                                "such file or directory"));
}

// ---- ResolveTrueNorth -----------------------------------------------------

TrueNorthOptions Munich() {
  TrueNorthOptions options;
  options.declination_source = DeclinationSource::kWmm;
  options.latitude_deg = 48.137;
  options.longitude_deg = 11.575;
  options.altitude_m = 520.0;
  return options;
}

constexpr double k2026 = 1767225600.0;  // 2026-01-01T00:00Z

TEST(TrueNorth, FixedUsesTheConfiguredDeclination) {
  TrueNorthOptions options;
  TrueNorth result;
  std::string error;
  ASSERT_TRUE(ResolveTrueNorth(options, 2.5, nullptr, k2026, 0.0, &result, &error));
  EXPECT_EQ(result.source, DeclinationSource::kFixed);
  EXPECT_EQ(result.declination_deg, 2.5);
  EXPECT_TRUE(result.warnings.empty());
  double lo, hi, f;
  EXPECT_FALSE(ModelFieldRange(options, result, &lo, &hi, &f));
}

TEST(TrueNorth, ClockConfigDateSavedDateAndEpoch) {
  const WmmCoefficients model = Shipped();
  TrueNorth result;
  std::string error;
  // The clock, inside the window: no warning.
  ASSERT_TRUE(ResolveTrueNorth(Munich(), 0.0, &model, k2026, 0.0, &result, &error));
  EXPECT_EQ(result.date, TrueNorthDate::kClock);
  EXPECT_DOUBLE_EQ(result.decimal_year, 2026.0);
  EXPECT_TRUE(result.warnings.empty());
  EXPECT_NEAR(result.declination_deg,
              EvaluateWmm(model, 48.137, 11.575, 0.52, 2026.0).declination_deg, 1e-12);
  EXPECT_GT(result.declination_deg, 3.0);  // Munich: about 4° east
  EXPECT_LT(result.declination_deg, 6.0);
  double lo, hi, f;
  ASSERT_TRUE(ModelFieldRange(Munich(), result, &lo, &hi, &f));
  EXPECT_NEAR(lo, 0.75 * f, 1e-9);
  EXPECT_NEAR(hi, 1.25 * f, 1e-9);
  EXPECT_GT(f, 47.0);
  EXPECT_LT(f, 50.0);
  // A board booted in 1970: the saved calibration's date, with a warning.
  ASSERT_TRUE(ResolveTrueNorth(Munich(), 0.0, &model, 12.0, k2026, &result, &error));
  EXPECT_EQ(result.date, TrueNorthDate::kSavedCalibration);
  EXPECT_DOUBLE_EQ(result.decimal_year, 2026.0);
  ASSERT_EQ(result.warnings.size(), 1u);
  EXPECT_THAT(result.warnings[0], HasSubstr("the system clock says 1970.0"));
  EXPECT_THAT(result.warnings[0], HasSubstr("saved calibration's date (2026.00)"));
  // ... and with no saved date the model's epoch.
  ASSERT_TRUE(ResolveTrueNorth(Munich(), 0.0, &model, 12.0, 0.0, &result, &error));
  EXPECT_EQ(result.date, TrueNorthDate::kModelEpoch);
  EXPECT_EQ(result.decimal_year, 2025.0);
  ASSERT_EQ(result.warnings.size(), 1u);
  EXPECT_THAT(result.warnings[0], HasSubstr("model epoch (2025.00)"));
  // A fixed date wins over the clock; outside the window: extrapolated with a warning.
  TrueNorthOptions late = Munich();
  late.date = "2031-06-01";
  ASSERT_TRUE(ResolveTrueNorth(late, 0.0, &model, k2026, 0.0, &result, &error));
  EXPECT_EQ(result.date, TrueNorthDate::kConfig);
  EXPECT_DOUBLE_EQ(result.decimal_year, DecimalYear(2031, 6, 1));
  ASSERT_EQ(result.warnings.size(), 1u);
  EXPECT_THAT(result.warnings[0], HasSubstr("outside the validity window"));
  EXPECT_THAT(result.warnings[0], HasSubstr("[2025.0, 2030.0)"));
  // A bad date is an error naming the key.
  late.date = "2026-02-30";
  EXPECT_FALSE(ResolveTrueNorth(late, 0.0, &model, k2026, 0.0, &result, &error));
  EXPECT_THAT(error, StartsWith("heading.date: must be a calendar date \"YYYY-MM-DD\""));
}

TEST(TrueNorth, BlackoutZoneIsReported) {
  const WmmCoefficients model = Shipped();
  TrueNorthOptions pole = Munich();
  pole.latitude_deg = 85.8;
  pole.longitude_deg = 139.0;
  pole.altitude_m = 0.0;
  TrueNorth result;
  std::string error;
  ASSERT_TRUE(ResolveTrueNorth(pole, 0.0, &model, k2026, 0.0, &result, &error));
  EXPECT_TRUE(result.blackout);
  ASSERT_EQ(result.warnings.size(), 1u);
  EXPECT_THAT(result.warnings[0], HasSubstr("blackout zone"));
}

TEST(TrueNorth, ParseIsoDate) {
  double year = 0.0;
  std::string error;
  EXPECT_TRUE(ParseIsoDate("2027-07-02", &year, &error));
  EXPECT_DOUBLE_EQ(year, DecimalYear(2027, 7, 2));
  for (const char* bad : {"2027-7-2", "27-07-02", "2027/07/02", "2027-07-02x", "-027-07-02",
                          "2027-+7-02", "3000-01-01", "", "2027-00-10"}) {
    EXPECT_FALSE(ParseIsoDate(bad, &year, &error)) << bad;
  }
}

}  // namespace
}  // namespace compassd

namespace compassd {
namespace {

TEST(ApplyTrueNorth, SetsTheDeclinationAndTheCalibratorsFieldRange) {
  TrueNorthOptions options = Munich();
  options.wmm_file = kCof;
  HeadingOptions heading;
  heading.declination_deg = 1.0;  // ignored with "wmm"
  CalibratorOptions calibration;
  calibration.rls.initial_field_uT = 30.0;  // outside the model's range: becomes F
  TrueNorth resolved;
  std::string error;
  ASSERT_TRUE(ApplyTrueNorth(options, k2026, 0.0, &heading, &calibration, &resolved, &error))
      << error;
  EXPECT_EQ(heading.declination_deg, resolved.declination_deg);
  const double f = resolved.field.total_nT / 1000.0;
  EXPECT_NEAR(calibration.rls.field_min_uT, 0.75 * f, 1e-9);
  EXPECT_NEAR(calibration.rls.field_max_uT, 1.25 * f, 1e-9);
  EXPECT_NEAR(calibration.buffered.field_min_uT, 0.75 * f, 1e-9);
  EXPECT_NEAR(calibration.rls.initial_field_uT, f, 1e-9);
  EXPECT_EQ(calibration.buffered.initial_field_uT, 45.0);  // inside: kept (the RLS scale)
  std::string why;
  EXPECT_TRUE(calibration.Validate(&why)) << why;
  EXPECT_THAT(resolved.summary, HasSubstr("plausible fitted field"));
  // Tolerance 0 keeps the configured range.
  options.field_tolerance_percent = 0.0;
  CalibratorOptions untouched;
  ASSERT_TRUE(ApplyTrueNorth(options, k2026, 0.0, &heading, &untouched, &resolved, &error));
  EXPECT_EQ(untouched.rls.field_min_uT, 22.0);
  EXPECT_EQ(untouched.rls.field_max_uT, 67.0);
  // "fixed" changes nothing.
  TrueNorthOptions fixed;
  HeadingOptions fixed_heading;
  fixed_heading.declination_deg = 2.0;
  CalibratorOptions fixed_calibration;
  ASSERT_TRUE(ApplyTrueNorth(fixed, k2026, 0.0, &fixed_heading, &fixed_calibration, &resolved,
                             &error));
  EXPECT_EQ(fixed_heading.declination_deg, 2.0);
  EXPECT_EQ(resolved.source, DeclinationSource::kFixed);
  EXPECT_EQ(fixed_calibration.rls.field_min_uT, 22.0);
  // A malformed coefficient file stops it, naming the file and line.
  options.wmm_file = std::string(COMPASSD_SOURCE_DIR) + "/config/wmm/README.md";
  EXPECT_FALSE(ApplyTrueNorth(options, k2026, 0.0, &heading, &calibration, &resolved, &error));
  EXPECT_THAT(error, HasSubstr("README.md:1: expected the header"));
}

}  // namespace
}  // namespace compassd
