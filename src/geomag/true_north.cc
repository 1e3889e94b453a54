#include "geomag/true_north.h"

#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstdio>

namespace compassd {
namespace {

std::string Printf(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string Printf(const char* format, ...) {
  char buffer[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buffer, sizeof buffer, format, args);
  va_end(args);
  return buffer;
}

// Days since 1970-01-01 → civil date (H. Hinnant's algorithm).
void CivilFromDays(int64_t z, int* year, int* month, int* day) {
  z += 719468;
  const int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const int64_t doe = z - era * 146097;
  const int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const int64_t mp = (5 * doy + 2) / 153;
  *day = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  *month = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  *year = static_cast<int>(yoe + era * 400 + (*month <= 2 ? 1 : 0));
}

}  // namespace

std::string_view ToString(DeclinationSource source) {
  return source == DeclinationSource::kWmm ? "wmm" : "fixed";
}

std::string_view ToString(TrueNorthDate date) {
  switch (date) {
    case TrueNorthDate::kNone: return "none";
    case TrueNorthDate::kConfig: return "config date";
    case TrueNorthDate::kClock: return "system clock";
    case TrueNorthDate::kSavedCalibration: return "saved calibration's date";
    case TrueNorthDate::kModelEpoch: return "model epoch";
  }
  return "?";
}

bool ParseIsoDate(std::string_view text, double* decimal_year, std::string* error) {
  int parts[3] = {0, 0, 0};
  const bool shape = text.size() == 10 && text[4] == '-' && text[7] == '-';
  if (shape) {
    const size_t begin[3] = {0, 5, 8};
    const size_t length[3] = {4, 2, 2};
    for (int i = 0; i < 3; ++i) {
      const char* first = text.data() + begin[i];
      const auto r = std::from_chars(first, first + length[i], parts[i]);
      if (r.ec != std::errc() || r.ptr != first + length[i] || *first == '-' || *first == '+') {
        parts[0] = -1;
      }
    }
  }
  const double year = shape && parts[0] >= 1900 && parts[0] <= 2200
                          ? DecimalYear(parts[0], parts[1], parts[2])
                          : -1.0;
  if (year < 0.0) {
    *error = "must be a calendar date \"YYYY-MM-DD\" (year 1900-2200), e.g. \"2026-03-01\", or "
             "\"\" for the system clock, got \"" + std::string(text.substr(0, 40)) + "\"";
    return false;
  }
  *decimal_year = year;
  return true;
}

double DecimalYearFromUnixSeconds(double unix_s) {
  const double days = std::floor(unix_s / 86400.0);
  int year = 1970, month = 1, day = 1;
  CivilFromDays(static_cast<int64_t>(days), &year, &month, &day);
  const double start = DecimalYear(year, month, day);
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  return start + (unix_s / 86400.0 - days) / (leap ? 366.0 : 365.0);
}

bool ResolveTrueNorth(const TrueNorthOptions& options, double fixed_declination_deg,
                      const WmmCoefficients* model, double clock_unix_s, double saved_unix_s,
                      TrueNorth* result, std::string* error) {
  TrueNorth out;
  if (options.declination_source == DeclinationSource::kFixed || model == nullptr) {
    out.declination_deg = fixed_declination_deg;
    out.summary = Printf("declination %.2f deg (fixed, [heading] declination_deg)",
                         fixed_declination_deg);
    *result = out;
    return true;
  }
  out.source = DeclinationSource::kWmm;
  const double epoch = model->epoch_year;
  const double until = model->valid_until_year();
  if (!options.date.empty()) {
    if (!ParseIsoDate(options.date, &out.decimal_year, error)) {
      *error = "heading.date: " + *error;
      return false;
    }
    out.date = TrueNorthDate::kConfig;
  } else {
    const double clock_year = DecimalYearFromUnixSeconds(clock_unix_s);
    if (clock_year >= epoch - 1.0) {
      out.decimal_year = clock_year;
      out.date = TrueNorthDate::kClock;
    } else {
      const double saved_year = saved_unix_s > 0.0 ? DecimalYearFromUnixSeconds(saved_unix_s) : 0.0;
      if (saved_year >= epoch - 1.0) {
        out.decimal_year = saved_year;
        out.date = TrueNorthDate::kSavedCalibration;
      } else {
        out.decimal_year = epoch;
        out.date = TrueNorthDate::kModelEpoch;
      }
      out.warnings.push_back(
          Printf("the system clock says %.1f, more than a year before the World Magnetic "
                 "Model's epoch %.1f: it is not set (no real-time clock?); the declination "
                 "uses the ", clock_year, epoch) +
          std::string(ToString(out.date)) + Printf(" (%.2f) instead; set the clock (e.g. "
          "systemd-timesyncd) or [heading] date = \"YYYY-MM-DD\"", out.decimal_year));
    }
  }
  if (out.decimal_year < epoch || out.decimal_year >= until) {
    out.warnings.push_back(Printf("the date %.2f is outside the validity window of the World "
                                  "Magnetic Model [%.1f, %.1f): declination extrapolated "
                                  "(error grows by about 0.1 deg per year); install a newer "
                                  "coefficient file ([heading] wmm_file)",
                                  out.decimal_year, epoch, until));
  }
  out.field = EvaluateWmm(*model, options.latitude_deg, options.longitude_deg,
                          options.altitude_m / 1000.0, out.decimal_year);
  out.declination_deg = out.field.declination_deg;
  out.blackout = out.field.blackout();
  if (out.blackout) {
    out.warnings.push_back(Printf("the horizontal field at latitude %.3f, longitude %.3f is %.0f nT, "
                                  "below 2000 nT (the World Magnetic Model's blackout zone near "
                                  "a magnetic pole): a compass cannot find north here; every "
                                  "heading is flagged (heading_t.blackout_zone)",
                                  options.latitude_deg, options.longitude_deg,
                                  out.field.horizontal_nT));
  }
  out.summary = Printf("declination %.2f deg (World Magnetic Model", out.declination_deg) +
                std::string(" ") + model->name.data() +
                Printf(" at %.4f N %.4f E", options.latitude_deg, options.longitude_deg) +
                Printf(" %.0f m, %.3f", options.altitude_m, out.decimal_year) + " from the " +
                std::string(ToString(out.date)) +
                Printf("; field %.2f uT, inclination %.2f deg", out.field.total_nT / 1000.0,
                       out.field.inclination_deg) + ")";
  *result = out;
  return true;
}

bool ModelFieldRange(const TrueNorthOptions& options, const TrueNorth& resolved, double* min_uT,
                     double* max_uT, double* model_uT) {
  if (resolved.source != DeclinationSource::kWmm || options.field_tolerance_percent <= 0.0) {
    return false;
  }
  const double f = resolved.field.total_nT / 1000.0;
  *model_uT = f;
  *min_uT = f * (1.0 - options.field_tolerance_percent / 100.0);
  *max_uT = f * (1.0 + options.field_tolerance_percent / 100.0);
  return true;
}

}  // namespace compassd
