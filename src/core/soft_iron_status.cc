// compassd — the soft-iron status of a calibrator (compassd/soft_iron_status.h).
#include "compassd/soft_iron_status.h"

#include <cmath>

#include "compassd/buffered_ellipsoid_calibrator.h"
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
    status.late_fits = stage->soft_iron_late_fits();
  } else if (const auto* buffered = dynamic_cast<const BufferedEllipsoidCalibrator*>(&calibrator)) {
    status.correction = buffered->correction();
    status.source = buffered->adopted() ? SoftIronSource::kLearnt : SoftIronSource::kIdentity;
    status.coverage = buffered->coverage();
    status.fits = buffered->ellipsoid_fits();
    status.adoptions = buffered->ellipsoid_adoptions();
    status.fallbacks = buffered->ellipsoid_fallbacks();
    status.fit_cpu_ns = buffered->ellipsoid_fit_cpu_ns();
  } else {
    return status;
  }
  const double deviation = SoftIronDeviation(status.correction);
  status.deviation = std::isfinite(deviation) ? deviation : 0.0;
  return status;
}

}  // namespace compassd
