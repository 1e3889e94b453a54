// The soft-iron stage's fit-schedule tests' shared fixture
// (test/core/soft_iron_fit_schedule_test.cc, the daemon's
// test/daemon/soft_iron_fit_thread_test.cc): a tumbling device with a few
// percent of soft iron about its offset, and a learning stage (enabled, no
// known W) in front of the default RLS.
#ifndef COMPASSD_TEST_CORE_SOFT_IRON_TEST_STAGE_H_
#define COMPASSD_TEST_CORE_SOFT_IRON_TEST_STAGE_H_

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "calibration_test_util.h"
#include "compassd/rls_calibrator.h"
#include "compassd/soft_iron_calibrator.h"

namespace compassd::testing {

// n samples at 100 Hz of a device tumbling once every 4 s (σ = 0.4 µT),
// distorted by a symmetric soft iron (condition about 1.2) about its offset.
inline std::vector<Eigen::Vector3d> SoftIronTumbleSamples(int n) {
  Stream s;
  s.offset_uT = Eigen::Vector3d(40.0, -25.0, 60.0);
  s.noise_uT = 0.4;
  Eigen::Matrix3d soft;
  soft << 1.08, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 1.0;
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d m = s.Sample(TumbleOrientation(0.01 * i, 4.0));
    samples.push_back(s.offset_uT + soft * (m - s.offset_uT));
  }
  return samples;
}

// A stage that learns W (fits computed inline until an executor is set).
inline std::unique_ptr<SoftIronCalibrator> MakeLearningSoftIronStage() {
  SoftIronOptions options;
  options.enabled = true;
  return std::make_unique<SoftIronCalibrator>(
      std::make_unique<RlsCalibrator>(RlsCalibratorOptions{}), options, 22.0, 67.0);
}

}  // namespace compassd::testing

#endif  // COMPASSD_TEST_CORE_SOFT_IRON_TEST_STAGE_H_
