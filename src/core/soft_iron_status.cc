// compassd — the soft-iron status of a calibrator (compassd/soft_iron_status.h).
#include "compassd/soft_iron_status.h"

#include <cmath>

#include "compassd/soft_iron_calibrator.h"
#include "compassd/soft_iron_estimator.h"

namespace compassd {

std::string_view ToString(SoftIronSource source) {
  switch (source) {
    case SoftIronSource::kOff: return "off";
    case SoftIronSource::kIdentity: return "identity";
    case SoftIronSource::kLearnt: return "learnt";
    case SoftIronSource::kKnown: return "known";
  }
  return "unknown";
}

SoftIronStatus SoftIronStatusOf(const Calibrator& calibrator) noexcept {
  SoftIronStatus status;
  if (const auto* stage = dynamic_cast<const SoftIronCalibrator*>(&calibrator)) {
    status.correction = stage->correction();
    const bool identity = status.correction.isIdentity(0.0);
    if (stage->options().use_known_correction) {
      status.source = SoftIronSource::kKnown;
    } else {
      status.source = identity ? SoftIronSource::kIdentity : SoftIronSource::kLearnt;
      status.coverage = stage->estimator().coverage();
    }
    status.fits = stage->soft_iron_fits();
    status.adoptions = stage->soft_iron_adoptions();
    status.fallbacks = stage->soft_iron_fallbacks();
    status.fit_cpu_ns = stage->soft_iron_fit_cpu_ns();
  } else {
    return status;
  }
  const double deviation = SoftIronDeviation(status.correction);
  status.deviation = std::isfinite(deviation) ? deviation : 0.0;
  return status;
}

}  // namespace compassd
