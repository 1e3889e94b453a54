#include "geomag/world_magnetic_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace compassd {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
// WGS 84 ellipsoid, km.
constexpr double kWgs84SemiMajorKm = 6378.137;
constexpr double kWgs84Flattening = 1.0 / 298.257223563;
constexpr double kWgs84EccentricitySquared = kWgs84Flattening * (2.0 - kWgs84Flattening);
// The model's reference radius (geomagnetic convention), km.
constexpr double kReferenceRadiusKm = 6371.2;
// Latitude clamp at the geographic poles (see the header).
constexpr double kMaxLatitudeDeg = 90.0 - 1e-7;

using Table = std::array<std::array<double, kWmmDegree + 1>, kWmmDegree + 1>;

// Schmidt semi-normalised P̆ₙᵐ(cos θ) and dP̆ₙᵐ/dθ for n, m ≤ 12.
void SchmidtLegendre(double cos_theta, double sin_theta, Table* p, Table* dp) {
  Table& P = *p;
  Table& dP = *dp;
  P[0][0] = 1.0;
  dP[0][0] = 0.0;
  for (int n = 1; n <= kWmmDegree; ++n) {
    // Sectoral term m = n.
    if (n == 1) {
      P[1][1] = sin_theta;
      dP[1][1] = cos_theta;
    } else {
      const double k = std::sqrt((2.0 * n - 1.0) / (2.0 * n));
      P[n][n] = k * sin_theta * P[n - 1][n - 1];
      dP[n][n] = k * (cos_theta * P[n - 1][n - 1] + sin_theta * dP[n - 1][n - 1]);
    }
    // m < n from the two previous degrees.
    for (int m = 0; m < n; ++m) {
      const double a = 2.0 * n - 1.0;
      const double b = n >= 2 ? std::sqrt(static_cast<double>((n - 1) * (n - 1) - m * m)) : 0.0;
      const double c = std::sqrt(static_cast<double>(n * n - m * m));
      const double p2 = n >= 2 && m <= n - 2 ? P[n - 2][m] : 0.0;
      const double dp2 = n >= 2 && m <= n - 2 ? dP[n - 2][m] : 0.0;
      P[n][m] = (a * cos_theta * P[n - 1][m] - b * p2) / c;
      dP[n][m] = (a * (cos_theta * dP[n - 1][m] - sin_theta * P[n - 1][m]) - b * dp2) / c;
    }
  }
}

bool IsLeapYear(int year) { return (year % 4 == 0 && year % 100 != 0) || year % 400 == 0; }

}  // namespace

WmmField EvaluateWmm(const WmmCoefficients& model, double latitude_deg, double longitude_deg,
                     double height_km, double decimal_year) {
  // 1. Geodetic → geocentric.
  const double lat_deg = std::clamp(latitude_deg, -kMaxLatitudeDeg, kMaxLatitudeDeg);
  const double lat = (std::isnan(latitude_deg) ? latitude_deg : lat_deg) * kDegToRad;
  const double lon = longitude_deg * kDegToRad;
  const double sin_lat = std::sin(lat);
  const double cos_lat = std::cos(lat);
  const double rc = kWgs84SemiMajorKm / std::sqrt(1.0 - kWgs84EccentricitySquared * sin_lat * sin_lat);
  const double p = (rc + height_km) * cos_lat;
  const double z = (rc * (1.0 - kWgs84EccentricitySquared) + height_km) * sin_lat;
  const double r = std::hypot(p, z);
  const double lat_c = std::asin(z / r);  // φ'
  const double cos_theta = std::sin(lat_c);
  const double sin_theta = std::cos(lat_c);

  // 2./3. Synthesis with the time-adjusted coefficients.
  Table P{};
  Table dP{};
  SchmidtLegendre(cos_theta, sin_theta, &P, &dP);
  const double dt = decimal_year - model.epoch_year;
  std::array<double, kWmmDegree + 1> cos_m{};
  std::array<double, kWmmDegree + 1> sin_m{};
  for (int m = 0; m <= kWmmDegree; ++m) {
    cos_m[m] = std::cos(m * lon);
    sin_m[m] = std::sin(m * lon);
  }
  double x_c = 0.0;
  double y_c = 0.0;
  double z_c = 0.0;
  const double ratio = kReferenceRadiusKm / r;
  double ratio_pow = ratio * ratio;  // (a/r)^(n+2) at n = 0
  for (int n = 1; n <= kWmmDegree; ++n) {
    ratio_pow *= ratio;
    double sum_x = 0.0;
    double sum_y = 0.0;
    double sum_z = 0.0;
    for (int m = 0; m <= n; ++m) {
      const double g = model.g[n][m] + dt * model.g_dot[n][m];
      const double h = model.h[n][m] + dt * model.h_dot[n][m];
      const double gh_cos = g * cos_m[m] + h * sin_m[m];
      sum_x += gh_cos * dP[n][m];
      sum_y += m * (g * sin_m[m] - h * cos_m[m]) * P[n][m];
      sum_z += gh_cos * P[n][m];
    }
    x_c += ratio_pow * sum_x;
    y_c += ratio_pow * sum_y;
    z_c -= (n + 1) * ratio_pow * sum_z;
  }
  y_c /= sin_theta;  // 1 / cos φ'

  // 4. Rotate into the geodetic frame.
  const double psi = lat_c - lat;
  WmmField field;
  field.north_nT = x_c * std::cos(psi) - z_c * std::sin(psi);
  field.east_nT = y_c;
  field.down_nT = x_c * std::sin(psi) + z_c * std::cos(psi);
  // 5. Derived elements.
  field.horizontal_nT = std::hypot(field.north_nT, field.east_nT);
  field.total_nT = std::hypot(field.horizontal_nT, field.down_nT);
  field.declination_deg = std::atan2(field.east_nT, field.north_nT) * kRadToDeg;
  field.inclination_deg = std::atan2(field.down_nT, field.horizontal_nT) * kRadToDeg;
  return field;
}

double DecimalYear(int year, int month, int day) {
  static constexpr int kDaysBefore[12] = {0, 31, 59, 90, 120, 151, 181, 212, 243, 273, 304, 334};
  static constexpr int kDaysIn[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (month < 1 || month > 12 || day < 1) return -1.0;
  const bool leap = IsLeapYear(year);
  const int days_in_month = kDaysIn[month - 1] + (month == 2 && leap ? 1 : 0);
  if (day > days_in_month) return -1.0;
  const int day_of_year = kDaysBefore[month - 1] + (month > 2 && leap ? 1 : 0) + day;
  return year + (day_of_year - 1) / (leap ? 366.0 : 365.0);
}

}  // namespace compassd
