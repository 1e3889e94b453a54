// compassd — reading a World Magnetic Model coefficient file (NOAA's
// WMM.COF format; the shipped WMM2025 file is config/wmm/WMM2025.COF,
// installed as ${datadir}/compassd/WMM2025.COF).
//
// Format (one record per line, blanks separate the fields):
//   line 1      epoch (decimal year), model name, release date
//               "    2025.0            WMM-2025     11/13/2024"
//   then        n m g h ġ ḣ       degree, order, nT, nT, nT/year, nT/year
//               for every 1 ≤ n ≤ 12, 0 ≤ m ≤ n, each pair exactly once
//   last        a line of '9's (NOAA's end marker; NOAA writes two);
//               nothing but blank lines or more such lines after it
// A file that breaks any of these rules (a missing or repeated (n, m), a
// non-finite number, text after a number, no end marker, a truncated file)
// is rejected with the file name, the line number and what was expected —
// the daemon never runs on a partly read model. Windows line ends are
// accepted (NOAA's zip ships them).
#ifndef COMPASSD_GEOMAG_WMM_COEFFICIENTS_FILE_H_
#define COMPASSD_GEOMAG_WMM_COEFFICIENTS_FILE_H_

#include <string>
#include <string_view>

#include "geomag/world_magnetic_model.h"

namespace compassd {

// Parses the text of a coefficient file. `source_name` names it in error
// messages ("<source_name>:<line>: ..."). No I/O.
bool ParseWmmCoefficients(std::string_view text, std::string_view source_name,
                          WmmCoefficients* model, std::string* error);

// Reads and parses the file at `path` (at most 1 MiB). Errors name the path
// and errno's text.
bool LoadWmmCoefficientsFile(const std::string& path, WmmCoefficients* model, std::string* error);

// The coefficient file installed with compassd (COMPASSD_WMM_FILE, fixed
// at build time: ${CMAKE_INSTALL_FULL_DATADIR}/compassd/WMM2025.COF); when
// that does not exist (a build run before `cmake --install`), the source
// tree's config/wmm/WMM2025.COF.
std::string_view DefaultWmmCoefficientsPath();

}  // namespace compassd

#endif  // COMPASSD_GEOMAG_WMM_COEFFICIENTS_FILE_H_
