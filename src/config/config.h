// compassd — the configuration schema: one plain struct per table of the
// TOML config file (config/compassd.toml, installed as
// /etc/compassd/compassd.toml).
//
// Every member below is named exactly like its key in the file, and a
// struct's position in DaemonConfig is its table: `c.sensor.iio.mode` is the
// key `mode` of the table `[sensor.iio]` (one exception: the flat
// [sensor.sim] table spreads over SimSensorConfig's two structs). The default member initialisers ARE
// the defaults of the file — the loader starts from a default-constructed
// DaemonConfig and overwrites only the keys that are present, and a test
// checks that the shipped file parses to exactly DaemonConfig{} and names
// every key. The calibrator and heading tables reuse the core option structs
// (include/compassd/), so their tuned defaults live in one place only.
//
// Units are part of every name that has one (_uT, _hz, _s, _ms, _deg,
// _mps2). Ranges are stated beside each member (for the reused structs, in
// their headers and in config/compassd.toml); the loader
// (config/config_loader.h, keys in config_schema.cc) enforces them and names
// the file and line of any violation. Structs here are plain data: no
// validation, no I/O.
//
// Conventions shared with the rest of compassd:
//   * Frames: device X right, Y forward (top edge), Z out of the face
//     (include/compassd/imu_sample.h). A mount matrix maps a sensor's own
//     axes to the device frame: v_device = M · v_sensor.
//   * An empty string means "not set / automatic" wherever a string is
//     optional; the comment says what automatic means.
#ifndef COMPASSD_CONFIG_CONFIG_H_
#define COMPASSD_CONFIG_CONFIG_H_

#include <cstdint>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "compassd/calibrator_options.h"
#include "compassd/heading_filter.h"
#include "compassd/heading_solver.h"
#include "compassd/vertical_field_monitor.h"
#include "geomag/true_north.h"
#include "sim/handheld_simulator.h"
#include "sim/sim_types.h"

namespace compassd {

// ---- [sensor] --------------------------------------------------------------

// [sensor] source: where samples come from.
enum class SensorSourceKind : uint8_t {
  kSim = 0,     // "sim": the built-in simulated phone-like device (no hardware)
  kReplay = 1,  // "replay": a recorded CSV file
  kIio = 2,     // "iio": Linux IIO devices (sysfs / character device)
  kI2c = 3,     // "i2c": chips driven directly over /dev/i2c-N
};

// [sensor.sim]: the built-in simulated device (compassd_sim): a phone
// handled by hand — turned, tilted, put down — with a hard-iron offset and
// now and then a passing magnet. One flat table whose keys are the members
// of the simulator's own option structs (their defaults are the defaults),
// e.g. sensor.sim.earth_field_uT → device.earth_field_uT,
// sensor.sim.magnets_per_minute → handheld.magnets_per_minute. Not a key:
// device.start_utime (the daemon stamps samples with CLOCK_MONOTONIC).
struct SimSensorConfig {
  SimDeviceOptions device;    // sensor, field, noise (sim/sim_types.h)
  HandheldOptions handheld;   // motion and magnets (sim/handheld_simulator.h)
};

// [sensor.replay] pace.
enum class ReplayPace : uint8_t {
  kRecorded = 0,  // "recorded": samples delivered at the recording's time stamps
  kFast = 1,      // "fast": as fast as the loop can consume them
};

// [sensor.replay]: a CSV recording (compassd_io format).
struct ReplaySensorConfig {
  std::string file;                        // path of the CSV file; required for source = "replay"
  ReplayPace pace = ReplayPace::kRecorded;
  bool loop = false;                       // true: restart at the end instead of stopping
  // When `file` is an LCM log (io/lcm_log_reader.h): the raw_t channel.
  std::string channel = "COMPASS_RAW";
};

// [sensor.iio] mode.
enum class IioMode : uint8_t {
  kPolled = 0,    // "polled": read in_*_raw sysfs attributes every cycle
  kBuffered = 1,  // "buffered": scan elements through /dev/iio:deviceN
};

// [sensor.iio]: Linux Industrial I/O devices.
struct IioSensorConfig {
  // Each device is named by its IIO name (e.g. "ak8975"), its label, or its
  // "iio:deviceN" directory. "" = the first device with in_magn_* channels
  // (magnetometer) / in_accel_* channels (accelerometer). Both may name the
  // same combo device.
  std::string magnetometer;
  std::string accelerometer;
  IioMode mode = IioMode::kPolled;
  double sampling_frequency_hz = 0.0;  // written to sampling_frequency; 0 = leave as is; [0, 10000]
  std::string trigger;                 // IIO trigger name (hrtimer, sysfs); "" = the device's own
  int buffer_length = 64;              // kernel buffer length, samples, [1, 65536] (buffered mode)
  int watermark = 1;                   // samples per wake-up, [1, buffer_length] (buffered mode)
  std::string sysfs_root = "/sys/bus/iio/devices";  // overridable for tests; absolute path
  std::string dev_root = "/dev";                    // where iio:deviceN nodes live; absolute path
  // Gauss per count for all three magnetometer axes, replacing the driver's
  // in_magn_scale (and compassd's known-driver corrections, see
  // hardware/iio_source.h); 0 = use the driver's; [0, 1].
  double magnetometer_scale_override = 0.0;
};

// [sensor.i2c]: chips driven directly through the i2c-dev interface.
struct I2cSensorConfig {
  std::string bus = "/dev/i2c-1";         // i2c-dev node; absolute path
  // One of kI2cMagnetometerChips (below).
  std::string magnetometer_chip = "qmc5883l";
  // 7-bit address, 0x03–0x77; 0 = the chip's usual address (e.g. 0x0d
  // qmc5883l, 0x1e hmc5883l/lis3mdl).
  int magnetometer_address = 0;
  // One of kI2cAccelerometerChips (below).
  std::string accelerometer_chip = "lis3dh";
  int accelerometer_address = 0;          // as magnetometer_address (0x18 lis3dh, 0x53 adxl345, 0x68 mpu6050)
  // Chip-specific settings; 0 = the driver's default. Checked loosely here
  // (sign and plausibility), exactly by the driver, which names the values
  // the chip supports.
  double magnetometer_range_uT = 0.0;     // full scale, µT (800 = ±8 G), [0, 10000]
  double accelerometer_range_g = 0.0;     // full scale, g (2, 4, 8, 16), [0, 64]
  double data_rate_hz = 0.0;              // output data rate of both chips, Hz, [0, 10000]
};

// Chips the i2c driver knows (src/hardware/chips/; a hardware test checks
// that the two lists agree).
inline constexpr std::string_view kI2cMagnetometerChips[] = {
    "qmc5883l", "hmc5883l", "lis3mdl"};
inline constexpr std::string_view kI2cAccelerometerChips[] = {
    "lis3dh", "adxl345", "mpu6050"};

// [sensor.data_ready] edge.
enum class GpioEdge : uint8_t {
  kRising = 0,   // "rising"
  kFalling = 1,  // "falling"
  kBoth = 2,     // "both"
};

// [sensor.data_ready]: optional data-ready interrupt line (libgpiod). The
// source then sleeps on the line's edge events instead of a timer.
struct DataReadyConfig {
  std::string gpio_chip;                 // "gpiochip0" or "/dev/gpiochip0"; "" = not wired
  int line = 0;                          // line offset on the chip, [0, 65535]
  GpioEdge edge = GpioEdge::kRising;
  bool active_low = false;               // the line is active low
  int timeout_ms = 100;                  // no edge for this long → poll instead, [1, 60000]
};

// [sensor.faults]: detecting and recovering from a failing sensor.
struct SensorFaultConfig {
  double stuck_after_s = 2.0;     // identical readings this long → rejected as stuck; 0 = off; [0, 3600]
  int retry_initial_ms = 100;     // first re-open delay after an I/O error, [1, 600000]
  int retry_max_ms = 5000;        // backoff doubles up to this, [retry_initial_ms, 600000]
};

// [sensor]
struct SensorConfig {
  SensorSourceKind source = SensorSourceKind::kSim;
  SimSensorConfig sim;
  ReplaySensorConfig replay;
  IioSensorConfig iio;
  I2cSensorConfig i2c;
  DataReadyConfig data_ready;
  SensorFaultConfig faults;
};

// ---- [loop] ----------------------------------------------------------------

struct LoopConfig {
  double rate_hz = 100.0;  // realtime loop rate, Hz, [1, 1000]
};

// ---- [frames] --------------------------------------------------------------

// Sensor mounting. The sample handed to the calibrator is
//   v_device = M_config · (use_kernel_mount_matrix ? M_kernel : I) · v_sensor
// where M_kernel is the IIO in_*_mount_matrix (identity when the kernel has
// none, and for the sim, replay and i2c sources). To override the kernel's
// matrix set use_kernel_mount_matrix = false and give the full matrix here.
// Each matrix must be orthonormal (M·Mᵀ = I, det = ±1, within 1e-3 per
// element so that 0.7071 may stand for √½).
struct FramesConfig {
  bool use_kernel_mount_matrix = true;
  Eigen::Matrix3d mag_mount_matrix = Eigen::Matrix3d::Identity();    // rows = device axes
  Eigen::Matrix3d accel_mount_matrix = Eigen::Matrix3d::Identity();
};

// ---- [lcm] -----------------------------------------------------------------

// Who may send commands (reset, save, mode) on command_channel
// (lcm/command_listener.h): "off" nobody (no listener); "local" only this
// host (enforced by a kernel socket filter on the datagram's origin);
// "authenticated" this host, and other hosts with a valid HMAC made with
// the key in command_key_file.
enum class CommandPolicy : uint8_t {
  kOff = 0,            // "off"
  kLocal = 1,          // "local"
  kAuthenticated = 2,  // "authenticated"
};

struct LcmConfig {
  // LCM provider URL: udpm://, memq://, file://, tcpq://, mpudpm://.
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  // Channel names: non-empty, printable ASCII, no spaces.
  std::string heading_channel = "COMPASS_HEADING";
  std::string calibration_channel = "COMPASS_CALIBRATION";
  std::string status_channel = "COMPASS_STATUS";
  std::string raw_channel = "COMPASS_RAW";
  bool raw_enabled = false;                  // publish raw samples on raw_channel
  std::string command_channel = "COMPASS_COMMAND";  // subscribed: reset, save, mode
  double heading_rate_hz = 0.0;              // 0 = every sample; else [0, 1000]
  double calibration_rate_hz = 1.0;          // (0, 100]
  double status_rate_hz = 1.0;               // (0, 100]
  // Command channel access (issue 14): see CommandPolicy above.
  CommandPolicy commands = CommandPolicy::kLocal;
  // Key for "authenticated": "" = $CREDENTIALS_DIRECTORY/command.key (systemd
  // LoadCredential=) when set, else /etc/compassd/command.key. Absolute path.
  std::string command_key_file;
  // A signed command's utime (the daemon's clock from status_t) must be at
  // most this old, s, [1, 3600]; also how long nonces are remembered.
  double command_window_s = 10.0;
};

// ---- [persistence] ---------------------------------------------------------

struct PersistenceConfig {
  // Where the calibration state file lives. "" = $STATE_DIRECTORY (set by
  // systemd's StateDirectory=), else /var/lib/compassd. Absolute path.
  std::string state_directory;
  double save_interval_s = 60.0;        // periodic save, s, [1, 86400] (flash wear)
  double min_offset_change_uT = 0.5;    // save only after the offset moved this much, [0, 100]
};

// ---- [realtime] ------------------------------------------------------------

struct RealtimeConfig {
  int sched_fifo_priority = 0;  // SCHED_FIFO priority of the loop thread; 0 = off, [0, 99]
  bool lock_memory = false;     // mlockall(MCL_CURRENT | MCL_FUTURE) at start-up
  int cpu_affinity = -1;        // pin the loop thread to this CPU; -1 = none, [-1, 1023]
};

// ---- [log] -----------------------------------------------------------------

enum class LogLevel : uint8_t {
  kError = 0,    // "error"
  kWarning = 1,  // "warning"
  kInfo = 2,     // "info"
  kDebug = 3,    // "debug"
};

struct LogConfig {
  LogLevel level = LogLevel::kInfo;
  double cpu_cost_interval_s = 60.0;  // log the calibrator's CPU cost this often; 0 = never; [0, 86400]
};

// ---- the whole file --------------------------------------------------------

struct DaemonConfig {
  SensorConfig sensor;               // [sensor], [sensor.*]
  LoopConfig loop;                   // [loop]
  CalibratorOptions calibration;     // [calibration] mode, [calibration.rls], [calibration.buffered]
  VerticalFieldMonitorOptions vertical_check;  // [calibration.vertical_check] (compassd/vertical_field_monitor.h)
  HeadingOptions heading;            // [heading]
  HeadingFilterOptions heading_filter;  // [heading.filter] (compassd/heading_filter.h)
  // [heading] declination_source, latitude_deg, longitude_deg, altitude_m, date, wmm_file,
  // field_tolerance_percent: true north from the World Magnetic Model (geomag/true_north.h).
  TrueNorthOptions true_north;
  FramesConfig frames;               // [frames]
  LcmConfig lcm;                     // [lcm]
  PersistenceConfig persistence;     // [persistence]
  RealtimeConfig realtime;           // [realtime]
  LogConfig log;                     // [log]
};

// Names as written in the config file ("sim", "recorded", "polled", ...).
std::string_view ToString(SensorSourceKind kind);
std::string_view ToString(ReplayPace pace);
std::string_view ToString(IioMode mode);
std::string_view ToString(GpioEdge edge);
std::string_view ToString(LogLevel level);
std::string_view ToString(CommandPolicy policy);

}  // namespace compassd

#endif  // COMPASSD_CONFIG_CONFIG_H_
