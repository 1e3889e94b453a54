// compassd — the built-in simulated sensor ([sensor] source = "sim").
//
// Wraps HandheldSimulator (compassd_sim): an endless, allocation-free stream
// of a phone being handled — turned, tilted, put down — with the hard-iron
// offset, field, dip, noise and optional passing magnets of [sensor.sim].
// One Read() is one simulated sample (the simulation advances by
// 1 / sim.rate_hz per read whatever the loop rate); the sample is stamped
// with CLOCK_MONOTONIC like a hardware sample. Lets the README's command run
// on a machine without any sensor.
#ifndef COMPASSD_SOURCES_SIM_SOURCE_H_
#define COMPASSD_SOURCES_SIM_SOURCE_H_

#include <memory>
#include <string>

#include "config/config.h"
#include "sim/handheld_simulator.h"
#include "sources/sensor_source.h"

namespace compassd {

class SimSource final : public SensorSource {
 public:
  explicit SimSource(const SimSensorConfig& config);

  bool Open(std::string* error) override;
  void Close() noexcept override;
  ReadResult Read(ImuSample* sample) noexcept override;
  double nominal_rate_hz() const noexcept override { return config_.device.rate_hz; }
  const SensorIdentity& identity() const noexcept override { return identity_; }

 private:
  SimSensorConfig config_;
  SensorIdentity identity_;
  std::unique_ptr<HandheldSimulator> simulator_;
};

}  // namespace compassd

#endif  // COMPASSD_SOURCES_SIM_SOURCE_H_
