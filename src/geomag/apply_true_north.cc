#include "geomag/apply_true_north.h"

#include <cstdio>

#include "geomag/wmm_coefficients_file.h"

namespace compassd {
namespace {

template <typename Options>
void SetFieldRange(Options* o, double min_uT, double max_uT, double model_uT) {
  o->field_min_uT = min_uT;
  o->field_max_uT = max_uT;
  if (o->initial_field_uT < min_uT || o->initial_field_uT > max_uT) o->initial_field_uT = model_uT;
}

}  // namespace

bool ApplyTrueNorth(const TrueNorthOptions& options, double clock_unix_s, double saved_unix_s,
                    HeadingOptions* heading, CalibratorOptions* calibration, TrueNorth* resolved,
                    std::string* error) {
  if (options.declination_source == DeclinationSource::kFixed) {
    return ResolveTrueNorth(options, heading->declination_deg, nullptr, clock_unix_s,
                            saved_unix_s, resolved, error);
  }
  WmmCoefficients model;
  const std::string path =
      options.wmm_file.empty() ? std::string(DefaultWmmCoefficientsPath()) : options.wmm_file;
  if (!LoadWmmCoefficientsFile(path, &model, error)) return false;
  if (!ResolveTrueNorth(options, heading->declination_deg, &model, clock_unix_s, saved_unix_s,
                        resolved, error)) {
    return false;
  }
  heading->declination_deg = resolved->declination_deg;
  double min_uT = 0.0, max_uT = 0.0, model_uT = 0.0;
  if (ModelFieldRange(options, *resolved, &min_uT, &max_uT, &model_uT)) {
    SetFieldRange(&calibration->rls, min_uT, max_uT, model_uT);
    SetFieldRange(&calibration->buffered, min_uT, max_uT, model_uT);
    char text[160];
    std::snprintf(text, sizeof text,
                  "; plausible fitted field %.1f-%.1f uT (model %.2f uT +-%.0f %%)", min_uT,
                  max_uT, model_uT, options.field_tolerance_percent);
    resolved->summary += text;
  }
  return true;
}

}  // namespace compassd
