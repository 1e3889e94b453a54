// compassd — which declination turns the magnetic heading into the true one:
// the fixed [heading] declination_deg, or the World Magnetic Model's at the
// configured place and date ([heading] declination_source = "wmm").
//
// The date, in this order:
//   1. [heading] date = "YYYY-MM-DD" when set (tests, replays of old runs);
//   2. the system clock (CLOCK_REALTIME), unless it is obviously not set: a
//      board without a real-time clock boots in 1970, and 55 years of
//      secular variation extrapolated backwards would be nonsense. A clock
//      more than one year before the model's epoch is taken as unset (a
//      model is published a few weeks before its epoch, so no real date
//      that a build shipping it sees is earlier than that);
//   3. then the date of the saved calibration (its wall time, if that clock
//      was set), else the model's epoch — with a warning either way.
// Outside the model's validity window (epoch to epoch + 5 years) the
// declination is still computed (secular variation extrapolated) with a
// warning: a few years late costs about 0.1°/year, far less than no
// correction at all; the fix is a newer coefficient file.
//
// Where the horizontal field is below 2000 nT (NOAA's blackout zone, near
// the magnetic poles) a compass cannot find north: the resolution says so
// and the daemon flags every heading.
//
// The model's total intensity F also replaces the calibrator's generic
// plausible field range (22–67 µT covers the whole Earth) with
// F · (1 ± field_tolerance_percent / 100): a fitted field far from the local
// one is an enclosure or a wrong scale, not the Earth. Pure functions: the
// caller reads the clock, the state file and the coefficient file.
#ifndef COMPASSD_GEOMAG_TRUE_NORTH_H_
#define COMPASSD_GEOMAG_TRUE_NORTH_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "geomag/world_magnetic_model.h"

namespace compassd {

enum class DeclinationSource : uint8_t {
  kFixed = 0,  // "fixed": [heading] declination_deg
  kWmm = 1,    // "wmm": the World Magnetic Model at latitude/longitude/altitude and date
};
std::string_view ToString(DeclinationSource source);

// The [heading] keys of the true-north correction (config/compassd.toml).
struct TrueNorthOptions {
  DeclinationSource declination_source = DeclinationSource::kFixed;
  double latitude_deg = 0.0;    // geodetic (WGS 84), north positive, [-90, 90]
  double longitude_deg = 0.0;   // east positive, [-180, 180]
  double altitude_m = 0.0;      // above the WGS 84 ellipsoid, [-1000, 850000] (the WMM's range)
  std::string date;             // "YYYY-MM-DD"; "" = the system clock
  std::string wmm_file;         // coefficient file; "" = the installed WMM2025.COF
  // Plausible fitted field = model F · (1 ± this / 100); 0 = keep the
  // calibrator's field_min_uT / field_max_uT. [0, 90].
  double field_tolerance_percent = 25.0;
  // The calibrated field's dip must match the model's inclination within
  // this (plus the calibration's own σ), degrees, averaged over 10 s
  // (compassd/inclination_monitor.h); 0 = no inclination check. [0, 90].
  double inclination_tolerance_deg = 3.0;
};

// Where the date of the model evaluation came from.
enum class TrueNorthDate : uint8_t {
  kNone = 0,               // source = fixed: no model
  kConfig = 1,             // [heading] date
  kClock = 2,              // the system clock
  kSavedCalibration = 3,   // clock unset: the saved calibration's date
  kModelEpoch = 4,         // clock unset and no saved date: the model's epoch
};
std::string_view ToString(TrueNorthDate date);

struct TrueNorth {
  DeclinationSource source = DeclinationSource::kFixed;
  double declination_deg = 0.0;  // the one applied, east positive
  double decimal_year = 0.0;     // the date used (0 when fixed)
  TrueNorthDate date = TrueNorthDate::kNone;
  WmmField field;                // the model's field there and then (zero when fixed)
  bool blackout = false;         // H < 2000 nT: no compass heading possible there
  std::vector<std::string> warnings;  // to log once (validity window, clock, blackout)
  std::string summary;           // one line for the log: what was applied and why
};

// Parses "YYYY-MM-DD" (a real calendar date, year 1900–2200) into a decimal
// year (DecimalYear); false with *error otherwise.
bool ParseIsoDate(std::string_view text, double* decimal_year, std::string* error);

// The decimal year of a Unix time (UTC), seconds.
double DecimalYearFromUnixSeconds(double unix_s);

// Resolves the declination. `model` may be null when source is fixed.
// `clock_unix_s`: CLOCK_REALTIME now; `saved_unix_s`: the saved
// calibration's wall time (0 = none). Returns false with *error only for
// an invalid [heading] date.
bool ResolveTrueNorth(const TrueNorthOptions& options, double fixed_declination_deg,
                      const WmmCoefficients* model, double clock_unix_s, double saved_unix_s,
                      TrueNorth* result, std::string* error);

// The calibrator's plausible field range from the model: F·(1 ∓ tol), µT.
// False when not applicable (fixed source, tolerance 0).
bool ModelFieldRange(const TrueNorthOptions& options, const TrueNorth& resolved,
                     double* min_uT, double* max_uT, double* model_uT);

}  // namespace compassd

#endif  // COMPASSD_GEOMAG_TRUE_NORTH_H_
