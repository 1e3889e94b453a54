// compassd — applying the true-north resolution (geomag/true_north.h) to the
// options the daemon and compass-replay run with: the declination the
// heading solver adds, and the calibrators' plausible field range.
//
// With [heading] declination_source = "wmm": loads the coefficient file
// ([heading] wmm_file, "" = the installed one), resolves the date and the
// declination, sets heading->declination_deg to the model's, and — unless
// field_tolerance_percent is 0 — replaces field_min_uT / field_max_uT of
// both calibrators with the model's F · (1 ∓ tolerance) (initial_field_uT,
// also the RLS scale, is kept unless it falls outside; then it becomes F).
// With "fixed" nothing changes and the resolution just records the fixed
// declination. Errors (an unreadable or malformed coefficient file, a bad
// date) name the file or key; the caller refuses to start, as for any other
// config error.
#ifndef COMPASSD_GEOMAG_APPLY_TRUE_NORTH_H_
#define COMPASSD_GEOMAG_APPLY_TRUE_NORTH_H_

#include <string>

#include "compassd/calibrator_options.h"
#include "compassd/heading_solver.h"
#include "geomag/true_north.h"

namespace compassd {

// `clock_unix_s`: CLOCK_REALTIME now; `saved_unix_s`: the saved
// calibration's wall time, 0 = none. On success *resolved says what was
// applied (its summary and warnings are for the caller to log once).
bool ApplyTrueNorth(const TrueNorthOptions& options, double clock_unix_s, double saved_unix_s,
                    HeadingOptions* heading, CalibratorOptions* calibration, TrueNorth* resolved,
                    std::string* error);

}  // namespace compassd

#endif  // COMPASSD_GEOMAG_APPLY_TRUE_NORTH_H_
