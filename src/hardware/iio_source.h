// compassd — IioSource: magnetometer + accelerometer through the Linux IIO
// subsystem (sysfs attributes, optionally the /dev/iio:deviceN buffer).
//
// Devices: `magnetometer` and `accelerometer` select devices under
// sysfs_root by label, name, "iio:deviceN" or absolute path
// (FindIioDevice); "" picks the first device with in_magn_x_raw /
// in_accel_x_raw, and an empty `accelerometer` prefers the magnetometer
// device itself when it carries accelerometer channels (combo chips). Open() re-runs the search every time, so after a
// driver re-bind (the device may come back as iio:device7) the daemon's
// Close()/Open() recovery finds it again.
//
// Values: per axis  v_sensor = (raw + offset) × scale  (IioVectorChannel),
// magnetometer Gauss → µT (×100; scale after the kernel quirks below),
// accelerometer m/s² as is; then
//   mag_device_uT     = M_kernel_mag   · v_sensor_mag
//   accel_device_mps2 = M_kernel_accel · v_sensor_accel
// where M_kernel_* is the device's mount matrix (iio_mount_matrix.h: the
// ABI's direction, v_board = M·v_chip), or the identity when the device has
// none or use_kernel_mount_matrix is false. The [frames] matrices of the
// config (M_config) are applied by the daemon on top, for every source
// (v_device = M_config · M_kernel · v_sensor, see config.h), so this source
// never applies them itself.
//
// Kernel scale quirks (iio_source.cc, kIioMagnScaleQuirks, keyed by the
// device's `name`): drivers whose in_magn_scale is known not to be in the
// ABI's Gauss per count get their scale multiplied by a fixed factor at
// Open(), reported once in notes(). Today one family: the hmc5843 driver
// (hmc5843, hmc5883, hmc5883l, hmc5983) reports 10^7/gain as
// IIO_VAL_INT_PLUS_NANO = 0.01/gain, 100× smaller than the data sheet's
// 1/gain G per count (HMC5883L default gain 1090 LSB/G: 0.000009174 instead
// of 0.000917), in Linux 6.1 and 6.12 alike; corrected ×100. Should a kernel
// fix the driver, its value would come out 100× too large after the
// correction: remove the entry then (or key it on the kernel release).
// [sensor.iio] magnetometer_scale_override (> 0) replaces the driver's scale
// and these corrections altogether, for a driver not (yet) in the table.
//
// Plausibility (every driver, no check at Open(): a scale cannot be judged
// without a field): a wrong or unknown-unit scale shows up as a field
// magnitude outside 22–67 µT (the Earth's field everywhere; RlsCalibrator /
// BufferedCalibrator field_min_uT/field_max_uT), which the calibrator never
// adopts — the heading stays invalid instead of being wrong. An uncorrected
// hmc58x3 reads ≈ 0.5 µT.
//
// Modes:
//   kPolled    Read() pread()s the in_*_raw attributes (kept open) and stamps
//              the sample with CLOCK_MONOTONIC after the last read. Timer
//              driven: event_fd() = -1, nominal_rate_hz() = the device's
//              sampling_frequency when it has one.
//   kBuffered  The magnetometer device's buffer is enabled (IioBufferSession)
//              with its x/y/z channels, the accelerometer's too when it is the
//              same device, and the timestamp (CLOCK_MONOTONIC, ns → µs).
//              event_fd() = /dev/iio:deviceN (POLLIN); each Read() takes one
//              scan (kNotReady when none is queued). With a separate
//              accelerometer device, compassd uses "buffered magnetometer +
//              polled accelerometer": the accelerometer's raw attributes are
//              read right after each magnetometer scan. (Rationale: the loop
//              waits on one descriptor; tilt changes slowly compared to the
//              sample period, so the newest accelerometer value is as good as
//              a timestamp-merged one, without a second buffer, trigger and
//              merge queue.)
//
// Faults (ReadResult, static `what`):
//   kError    pread/read failed (EIO, ENXIO, ENODEV after unbind), the device
//             directory vanished, the buffer hit EOF, or no scan arrived
//             within buffer_timeout_s (ETIMEDOUT). The daemon Close()s and
//             retries Open().
//   kRejected a raw value at the channel's limits or the chip's overflow
//             code (saturation: only this layer sees raw counts), a raw
//             attribute that is not an integer, a non-finite result.
//   Stuck values are detected by the daemon on the device-frame sample.
//
// Identity (persisted with the calibration): source "iio", chip = the
// `name` attribute, device = the physical device the IIO device belongs to
// (realpath of iio:deviceN without its last component, e.g.
// /sys/devices/platform/soc/fe804000.i2c/i2c-1/1-001e), not
// /sys/bus/iio/devices/iio:deviceN: N changes with probe order and re-binds,
// and a calibration must survive that. (A plain directory that is not a
// symlink, as in some test trees, is its own identity.) notes() name the
// iio:deviceN in use.
//
// Threading: see sensor_source.h — Open()/Close() outside the loop, Read()
// allocation-free and exception-free.
#ifndef COMPASSD_HARDWARE_IIO_SOURCE_H_
#define COMPASSD_HARDWARE_IIO_SOURCE_H_

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hardware/iio_buffer.h"
#include "hardware/iio_channel.h"
#include "hardware/iio_sysfs.h"
#include "sources/sensor_source.h"

namespace compassd {

enum class IioReadMode { kPolled, kBuffered };

struct IioSourceOptions {
  std::string magnetometer;   // label, name, "iio:deviceN" or path; "" = first with in_magn_x_raw
  std::string accelerometer;  // same; "" = the magnetometer device if a combo, else first with in_accel_x_raw
  IioReadMode mode = IioReadMode::kPolled;
  // Wanted sample rate; the nearest value of *_sampling_frequency_available
  // is written (and reported). 0 = leave the device's rate alone.
  double sampling_frequency_hz = 0.0;
  // Buffered mode: "" = the device's own trigger, "hrtimer:NAME" = create an
  // hrtimer trigger through configfs, otherwise an existing trigger's name.
  std::string trigger;
  int buffer_length = 64;  // 1..65536
  int watermark = 1;       // 1..buffer_length
  // Buffered mode: no scan for this long is a fault (kError ETIMEDOUT).
  // 0 = max(1 s, 10 sample periods).
  double buffer_timeout_s = 0.0;
  std::string sysfs_root = kIioDefaultSysfsRoot;
  std::string dev_root = kIioDefaultDevRoot;
  std::string configfs_root = kIioDefaultConfigfsRoot;
  // [frames] use_kernel_mount_matrix: false ignores the devices' mount
  // matrices (the config's own matrix then stands for the whole mounting).
  bool use_kernel_mount_matrix = true;
  // [sensor.iio] magnetometer_scale_override: Gauss per count for all three
  // magnetometer axes instead of the driver's scale (and the quirk table);
  // offsets are kept. 0 = the driver's scale. [0, 1].
  double magnetometer_scale_override_G = 0.0;
  // Receives one line per choice Open() made (devices, scale files, mount
  // matrix, chosen sampling frequency, trigger). Called outside the loop.
  std::function<void(const std::string&)> log;

  // Empty when valid, else a message naming the option and the fix.
  std::string Validate() const;
};

class IioSource final : public SensorSource {
 public:
  explicit IioSource(IioSourceOptions options);
  ~IioSource() override;

  bool Open(std::string* error) override;
  void Close() noexcept override;
  ReadResult Read(ImuSample* sample) noexcept override;

  int event_fd() const noexcept override;
  short event_mask() const noexcept override;
  double nominal_rate_hz() const noexcept override { return nominal_rate_hz_; }
  const SensorIdentity& identity() const noexcept override { return identity_; }

  // What the last Open() chose (same lines as passed to options.log).
  const std::vector<std::string>& notes() const noexcept { return notes_; }
  // Effective kernel mount matrices (identity when none or not used).
  const Eigen::Matrix3d& R_device_mag() const noexcept { return R_device_mag_; }
  const Eigen::Matrix3d& R_device_accel() const noexcept { return R_device_accel_; }

 private:
  bool OpenLocked(std::string* error);
  bool ConfigureRate(const IioDeviceInfo& device, std::string_view type, bool already_set,
                     std::string* error);
  ReadResult ReadPolled(ImuSample* sample) noexcept;
  ReadResult ReadBuffered(ImuSample* sample) noexcept;
  ReadResult Finish(const std::array<int64_t, 3>& mag_raw,
                    const std::array<int64_t, 3>& accel_raw, int64_t utime,
                    ImuSample* sample) noexcept;

  IioSourceOptions options_;
  SensorIdentity identity_;
  std::vector<std::string> notes_;
  IioVectorChannel mag_;
  IioVectorChannel accel_;
  Eigen::Matrix3d R_device_mag_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R_device_accel_ = Eigen::Matrix3d::Identity();
  IioPolledVectorReader mag_reader_;
  IioPolledVectorReader accel_reader_;
  IioBufferSession buffer_;
  std::vector<uint8_t> scan_;          // one scan, sized at Open()
  bool accel_in_scan_ = false;         // combo device in buffered mode
  bool open_ = false;
  double nominal_rate_hz_ = 0.0;
  int64_t buffer_timeout_ns_ = 0;
  int64_t last_scan_ns_ = 0;
};

// Validates the options and builds an (unopened) IioSource; nullptr and
// *error when the options are invalid. The caller Open()s it.
std::unique_ptr<SensorSource> MakeIioSource(const IioSourceOptions& options, std::string* error);

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_IIO_SOURCE_H_
