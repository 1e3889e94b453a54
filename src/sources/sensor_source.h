// compassd — where samples come from: the one interface behind every source
// (sim, replay, IIO polled/buffered, raw I²C).
//
// Threading and realtime contract:
//   * Open() runs outside the realtime loop (start-up, reload, recovery); it
//     may allocate, log and throw nothing — it reports failure through its
//     return value and *error, naming the device and the fix.
//   * Read() runs inside the realtime loop: no heap allocation, no
//     exceptions, no logging. The sensor read itself is the only blocking
//     I/O allowed. Failures are returned as a ReadStatus plus errno; the loop
//     hands them to the logging side, which names the device (identity()).
//   * event_fd() >= 0 means the source is event driven (data-ready GPIO
//     line, IIO buffer): the loop poll()s that descriptor for POLLIN (or
//     POLLPRI) instead of sleeping to an absolute deadline.
#ifndef COMPASSD_SOURCES_SENSOR_SOURCE_H_
#define COMPASSD_SOURCES_SENSOR_SOURCE_H_

#include <cstdint>
#include <string>

#include "compassd/imu_sample.h"

namespace compassd {

// Which physical sensor produced the samples; persisted with the calibration
// so that a saved offset is never applied to a different chip.
struct SensorIdentity {
  std::string source;        // "sim", "replay", "iio", "i2c"
  std::string mag_device;    // e.g. "/sys/bus/iio/devices/iio:device0", "/dev/i2c-1@0x1e"
  std::string mag_chip;      // e.g. "hmc5883l", "qmc5883l", "sim"
  std::string accel_device;
  std::string accel_chip;

  bool operator==(const SensorIdentity&) const = default;
};

enum class ReadStatus : uint8_t {
  kOk = 0,           // *sample filled
  kNotReady = 1,     // no new data yet (data-ready low, empty buffer): try next cycle
  kEndOfStream = 2,  // finite source exhausted (replay): stop the loop
  kError = 3,        // I/O failed: errno_value says why; the loop backs off and Reopen()s
  kRejected = 4,     // data read but unusable (saturated, overflow, stuck, non-finite)
};

struct ReadResult {
  ReadStatus status = ReadStatus::kOk;
  int errno_value = 0;            // for kError
  const char* what = nullptr;     // static string: which step failed / why rejected
};

class SensorSource {
 public:
  virtual ~SensorSource() = default;

  // Opens (or re-opens after a fault) every device the source needs.
  virtual bool Open(std::string* error) = 0;
  // Releases devices; Read() then fails until Open() succeeds again.
  virtual void Close() noexcept = 0;

  // Reads one sample (see the contract above).
  virtual ReadResult Read(ImuSample* sample) noexcept = 0;

  // Pollable descriptor for event-driven sources, or -1 for timer-driven.
  virtual int event_fd() const noexcept { return -1; }
  // Events to wait for on event_fd() (POLLIN or POLLPRI).
  virtual short event_mask() const noexcept { return 0; }
  // Called after event_fd() became ready, before Read() (e.g. to drain a
  // GPIO edge event). Realtime rules apply.
  virtual void AcknowledgeEvent() noexcept {}

  // Nominal sample rate in Hz, or 0 when the loop's configured rate rules.
  virtual double nominal_rate_hz() const noexcept { return 0.0; }

  // True when Read() hands out samples as fast as it is called without
  // waiting for real time (replay with pace = "fast"): the loop then runs
  // back to back instead of sleeping, and waits for the publisher instead of
  // dropping records.
  virtual bool free_running() const noexcept { return false; }

  virtual const SensorIdentity& identity() const noexcept = 0;
};

}  // namespace compassd

#endif  // COMPASSD_SOURCES_SENSOR_SOURCE_H_
