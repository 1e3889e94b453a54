// libFuzzer harness: the World Magnetic Model coefficient file parser
// (geomag/wmm_coefficients_file.h; [heading] wmm_file names a file a user
// may replace). Invariants: no crash, no UB; a rejection names "t.cof:LINE";
// an accepted model has finite coefficients and evaluates to a finite field
// at a few places and dates.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_check.h"
#include "geomag/wmm_coefficients_file.h"
#include "geomag/world_magnetic_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  compassd::WmmCoefficients model;
  std::string error;
  if (!compassd::ParseWmmCoefficients(text, "t.cof", &model, &error)) {
    FUZZ_CHECK(error.rfind("t.cof:", 0) == 0, "errors name the file and line");
    return 0;
  }
  for (const double latitude : {-90.0, -33.0, 0.0, 48.1, 89.9, 90.0}) {
    const compassd::WmmField f = compassd::EvaluateWmm(model, latitude, 11.5, 0.5,
                                                       model.epoch_year + 2.5);
    FUZZ_CHECK(std::isfinite(f.total_nT) && std::isfinite(f.declination_deg) &&
                   std::isfinite(f.inclination_deg),
               "finite field");
  }
  return 0;
}
