#include "sources/sim_source.h"

#include <time.h>

#include <cerrno>
#include <exception>

namespace compassd {

SimSource::SimSource(const SimSensorConfig& config) : config_(config) {
  identity_.source = "sim";
  identity_.mag_device = "sim";
  identity_.mag_chip = "sim";
  identity_.accel_device = "sim";
  identity_.accel_chip = "sim";
}

bool SimSource::Open(std::string* error) {
  if (simulator_) return true;  // re-open keeps the stream going
  try {
    simulator_ = std::make_unique<HandheldSimulator>(config_.device, config_.handheld);
  } catch (const std::exception& e) {
    *error = std::string("sim sensor: invalid [sensor.sim] settings: ") + e.what();
    return false;
  }
  return true;
}

void SimSource::Close() noexcept {
  // Nothing to release: keeping the simulator continues the same motion
  // after a re-open, as a real device would.
}

ReadResult SimSource::Read(ImuSample* sample) noexcept {
  if (!simulator_) return {ReadStatus::kError, ENODEV, "sim sensor not open"};
  SimSample sim;
  simulator_->Next(&sim);
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  *sample = sim.imu;
  sample->utime = static_cast<int64_t>(now.tv_sec) * 1'000'000 + now.tv_nsec / 1000;
  return {};
}

}  // namespace compassd
