// Bad config files of every kind, and the good paths: each error must start
// with the exact "FILE:LINE: key:" prefix.
#include "config/config_loader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace compassd {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

// Parses `text` as "t.toml"; returns the error ("" on success).
std::string ErrorOf(const std::string& text, DaemonConfig* config = nullptr) {
  DaemonConfig local;
  std::string error;
  const bool ok = ParseConfigString(text, "t.toml", config ? config : &local, &error);
  EXPECT_EQ(ok, error.empty()) << error;
  return error;
}

DaemonConfig Parse(const std::string& text) {
  DaemonConfig config;
  std::string error;
  EXPECT_TRUE(ParseConfigString(text, "t.toml", &config, &error)) << error;
  return config;
}

class TempFile {
 public:
  explicit TempFile(const std::string& text) {
    char name[] = "/tmp/compassd-config-test-XXXXXX";
    const int fd = ::mkstemp(name);
    EXPECT_GE(fd, 0);
    path_ = name;
    EXPECT_EQ(::write(fd, text.data(), text.size()), static_cast<ssize_t>(text.size()));
    ::close(fd);
  }
  ~TempFile() { ::unlink(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// ---- files -----------------------------------------------------------------

TEST(LoadConfigFile, MissingFileNamesThePath) {
  DaemonConfig config;
  std::string error;
  EXPECT_FALSE(LoadConfigFile("/nonexistent/compassd.toml", &config, &error));
  EXPECT_THAT(error, StartsWith("/nonexistent/compassd.toml: cannot open config file: "
                                "No such file or directory"));
}

TEST(LoadConfigFile, DirectoryIsAnError) {
  DaemonConfig config;
  std::string error;
  EXPECT_FALSE(LoadConfigFile("/tmp", &config, &error));
  EXPECT_THAT(error, StartsWith("/tmp: cannot read config file: it is a directory"));
}

TEST(LoadConfigFile, ErrorsNameTheFileAndLine) {
  TempFile file("# comment\n[loop]\nrate_hz = 5000\n");
  DaemonConfig config;
  std::string error;
  EXPECT_FALSE(LoadConfigFile(file.path(), &config, &error));
  EXPECT_EQ(error, file.path() + ":3: loop.rate_hz: must be in [1, 1000], got 5000.0");
}

TEST(LoadConfigFile, ReadsValues) {
  TempFile file("[loop]\nrate_hz = 50\n[heading]\ndeclination_deg = 2.5\n");
  DaemonConfig config;
  std::string error;
  ASSERT_TRUE(LoadConfigFile(file.path(), &config, &error)) << error;
  EXPECT_EQ(config.loop.rate_hz, 50.0);
  EXPECT_EQ(config.heading.declination_deg, 2.5);
}

TEST(ParseConfigString, HeadingFilterKeys) {
  // Default on, with the tuning of compassd/heading_filter.h.
  EXPECT_TRUE(DaemonConfig{}.heading_filter.enabled);
  DaemonConfig config = Parse("[heading.filter]\nangular_accel_dps2 = 90\nmax_gap_s = 2\n");
  EXPECT_TRUE(config.heading_filter.enabled);
  EXPECT_EQ(config.heading_filter.angular_accel_dps2, 90.0);
  EXPECT_EQ(config.heading_filter.max_gap_s, 2.0);
  // false and 0 disable it, true and 1 enable it.
  EXPECT_FALSE(Parse("[heading.filter]\nenabled = false\n").heading_filter.enabled);
  EXPECT_FALSE(Parse("[heading.filter]\nenabled = 0\n").heading_filter.enabled);
  EXPECT_TRUE(Parse("[heading.filter]\nenabled = 1\n").heading_filter.enabled);
  EXPECT_TRUE(Parse("[heading.filter]\nenabled = true\n").heading_filter.enabled);
  EXPECT_EQ(ErrorOf("[heading.filter]\nenabled = 2\n"),
            "t.toml:2: heading.filter.enabled: must be true or false (or 1 or 0), got integer 2");
  EXPECT_EQ(ErrorOf("[heading.filter]\nenabled = \"no\"\n"),
            "t.toml:2: heading.filter.enabled: must be true or false (or 1 or 0), got string \"no\"");
  EXPECT_EQ(ErrorOf("[heading.filter]\ngate_sigma = 1\n"),
            "t.toml:2: heading.filter.gate_sigma: must be in [2, 100], got 1.0");
  EXPECT_THAT(ErrorOf("[heading.filter]\nsmoothing = 1\n"), HasSubstr("heading.filter.smoothing"));
}

TEST(ParseConfigString, TrueNorthKeys) {
  EXPECT_EQ(DaemonConfig{}.true_north.declination_source, DeclinationSource::kFixed);
  const DaemonConfig config =
      Parse("[heading]\ndeclination_source = \"wmm\"\nlatitude_deg = 48.1\nlongitude_deg = -11.5\n"
            "altitude_m = 520\ndate = \"2026-03-01\"\nwmm_file = \"/opt/WMM.COF\"\n");
  EXPECT_EQ(config.true_north.declination_source, DeclinationSource::kWmm);
  EXPECT_EQ(config.true_north.latitude_deg, 48.1);
  EXPECT_EQ(config.true_north.longitude_deg, -11.5);
  EXPECT_EQ(config.true_north.altitude_m, 520.0);
  EXPECT_EQ(config.true_north.date, "2026-03-01");
  EXPECT_EQ(config.true_north.wmm_file, "/opt/WMM.COF");
  EXPECT_EQ(ErrorOf("[heading]\ndeclination_source = \"WMM\"\n"),
            "t.toml:2: heading.declination_source: must be one of \"fixed\", \"wmm\", got "
            "\"WMM\"; did you mean \"wmm\"?");
  EXPECT_EQ(ErrorOf("[heading]\ndate = \"2026-02-30\"\n"),
            "t.toml:2: heading.date: must be a calendar date \"YYYY-MM-DD\" (year 1900-2200), "
            "e.g. \"2026-03-01\", or \"\" for the system clock, got \"2026-02-30\"");
  EXPECT_THAT(ErrorOf("[heading]\nwmm_file = \"WMM.COF\"\n"),
              StartsWith("t.toml:2: heading.wmm_file: "));
}

TEST(ParseConfigString, EmptyFileGivesAllDefaults) {
  for (const std::string text : {"", "\n\n", "# only a comment\n", "[sensor]\n[calibration.rls]\n"}) {
    const DaemonConfig config = Parse(text);
    EXPECT_TRUE(ChangedKeys(DaemonConfig{}, config).empty()) << text;
  }
}

TEST(ParseConfigString, MissingKeysKeepDefaults) {
  const DaemonConfig config = Parse("[calibration.rls]\nforgetting_factor = 0.98\n");
  EXPECT_EQ(config.calibration.rls.forgetting_factor, 0.98);
  const std::vector<std::string> changed = ChangedKeys(DaemonConfig{}, config);
  ASSERT_EQ(changed.size(), 1u);
  EXPECT_EQ(changed[0], "calibration.rls.forgetting_factor: 0.999 -> 0.98");
}

TEST(ParseConfigString, FailureLeavesTheConfigUntouched) {
  DaemonConfig config;
  config.loop.rate_hz = 42.0;
  config.calibration.rls.forgetting_factor = 0.9;
  // The first key is fine, the second is not: nothing of the file is applied.
  EXPECT_NE(ErrorOf("[loop]\nrate_hz = 10\n[calibration.rls]\nforgetting_factor = 2\n", &config),
            "");
  EXPECT_EQ(config.loop.rate_hz, 42.0);
  EXPECT_EQ(config.calibration.rls.forgetting_factor, 0.9);
}

TEST(ParseConfigString, StartsFromDefaultsNotFromTheOutput) {
  DaemonConfig config;
  config.loop.rate_hz = 42.0;
  std::string error;
  ASSERT_TRUE(ParseConfigString("", "t.toml", &config, &error)) << error;
  EXPECT_EQ(config.loop.rate_hz, LoopConfig{}.rate_hz);
}

// ---- syntax ----------------------------------------------------------------

TEST(Syntax, ErrorNamesLineAndColumn) {
  const std::string error = ErrorOf("[loop]\nrate_hz = = 5\n");
  EXPECT_THAT(error, StartsWith("t.toml:2:11: syntax error: "));
}

TEST(Syntax, UnterminatedTableHeader) {
  EXPECT_THAT(ErrorOf("[sensor\nsource = \"sim\"\n"), StartsWith("t.toml:1:"));
}

TEST(Syntax, UnterminatedString) {
  EXPECT_THAT(ErrorOf("\n[lcm]\nurl = \"udpm://\n"), StartsWith("t.toml:3:"));
}

TEST(Syntax, DuplicateKey) {
  const std::string error = ErrorOf("[loop]\nrate_hz = 10\nrate_hz = 20\n");
  EXPECT_THAT(error, StartsWith("t.toml:3:"));
  EXPECT_THAT(error, HasSubstr("syntax error:"));
  EXPECT_THAT(error, HasSubstr("rate_hz"));
  EXPECT_THAT(error, HasSubstr("(a key or table may appear only once)"));
}

TEST(Syntax, DuplicateTable) {
  EXPECT_THAT(ErrorOf("[loop]\nrate_hz = 10\n\n[loop]\n"), StartsWith("t.toml:4:"));
}

// ---- unknown keys and tables -------------------------------------------------

TEST(UnknownKey, SuggestsTheClosestKeyOfTheTable) {
  const std::string error = ErrorOf("[calibration.rls]\nforgeting_factor = 0.99\n");
  EXPECT_THAT(error, StartsWith("t.toml:2: calibration.rls.forgeting_factor: unknown key; "
                                "did you mean forgetting_factor? ([calibration.rls] has: "
                                "forgetting_factor, initial_covariance,"));
}

TEST(UnknownKey, SuggestsAKeyWithItsUnit) {
  EXPECT_THAT(ErrorOf("[loop]\nrate = 50\n"),
              StartsWith("t.toml:2: loop.rate: unknown key; did you mean rate_hz?"));
  EXPECT_THAT(ErrorOf("[sensor.sim]\nmag_noise_ut = 1\n"),
              StartsWith("t.toml:2: sensor.sim.mag_noise_ut: unknown key; did you mean "
                         "mag_noise_uT?"));
}

TEST(UnknownKey, PointsToTheTableWhereTheKeyBelongs) {
  EXPECT_THAT(ErrorOf("[frames]\ndeclination_deg = 3\n"),
              StartsWith("t.toml:2: frames.declination_deg: unknown key in [frames]; it belongs "
                         "at heading.declination_deg ([frames] has: "));
}

TEST(UnknownKey, ListsTheKeysWhenNothingIsClose) {
  EXPECT_EQ(ErrorOf("[persistence]\nzzz = 1\n"),
            "t.toml:2: persistence.zzz: unknown key ([persistence] has: state_directory, "
            "save_interval_s, min_offset_change_uT)");
}

TEST(UnknownKey, AtTopLevel) {
  EXPECT_THAT(ErrorOf("rate_hz = 5\n"),
              StartsWith("t.toml:1: rate_hz: unknown key in the top level; it belongs at "
                         "loop.rate_hz or sensor.sim.rate_hz (the tables are: sensor, loop, calibration,"));
}

TEST(UnknownTable, SuggestsTheClosestTable) {
  EXPECT_THAT(ErrorOf("\n[calibraton]\nmode = \"rls\"\n"),
              StartsWith("t.toml:2: calibraton: unknown table; did you mean calibration? (the "
                         "tables are: "));
  EXPECT_THAT(ErrorOf("[calibration.rsl]\n"),
              StartsWith("t.toml:1: calibration.rsl: unknown table; did you mean rls? "
                         "([calibration] has: mode, rls, buffered, soft_iron, vertical_check)"));
}

TEST(UnknownKey, EveryOneIsReportedInFileOrder) {
  const std::string error = ErrorOf("[loop]\nzebra = 1\nrate_hz = 0\n[log]\nlevle = \"info\"\n");
  EXPECT_EQ(error.substr(0, error.find('\n')), "t.toml:2: loop.zebra: unknown key ([loop] has: rate_hz)");
  EXPECT_THAT(error, HasSubstr("\nt.toml:3: loop.rate_hz: must be in [1, 1000], got 0.0\n"));
  EXPECT_THAT(error, HasSubstr("\nt.toml:5: log.levle: unknown key; did you mean level?"));
}

TEST(UnknownKey, InDottedAndInlineForms) {
  EXPECT_THAT(ErrorOf("calibration.rls.forgeting_factor = 0.9\n"),
              StartsWith("t.toml:1: calibration.rls.forgeting_factor: unknown key; did you mean "
                         "forgetting_factor?"));
  EXPECT_THAT(ErrorOf("sensor = { sorce = \"iio\" }\n"),
              StartsWith("t.toml:1: sensor.sorce: unknown key; did you mean source?"));
}

// ---- types -----------------------------------------------------------------

TEST(WrongType, StringForNumber) {
  EXPECT_EQ(ErrorOf("[loop]\nrate_hz = \"100\"\n"),
            "t.toml:2: loop.rate_hz: must be a number, got string \"100\"");
}

TEST(WrongType, FloatForInteger) {
  EXPECT_EQ(ErrorOf("[calibration.buffered]\nbuffer_size = 200.5\n"),
            "t.toml:2: calibration.buffered.buffer_size: must be an integer, got float 200.5");
}

TEST(WrongType, IntegerIsAcceptedForANumber) {
  EXPECT_EQ(Parse("[loop]\nrate_hz = 50\n").loop.rate_hz, 50.0);
}

TEST(WrongType, NumberForString) {
  EXPECT_EQ(ErrorOf("[lcm]\nheading_channel = 5\n"),
            "t.toml:2: lcm.heading_channel: must be a string, got integer 5");
}

TEST(WrongType, StringForBool) {
  EXPECT_EQ(ErrorOf("[lcm]\nraw_enabled = \"yes\"\n"),
            "t.toml:2: lcm.raw_enabled: must be true or false, got string \"yes\"");
}

TEST(WrongType, ArrayOfWrongLength) {
  EXPECT_EQ(ErrorOf("[calibration.rls]\ninitial_offset_uT = [1.0, 2.0]\n"),
            "t.toml:2: calibration.rls.initial_offset_uT: must be an array of 3 numbers "
            "[x, y, z], got array of 2 elements");
}

TEST(WrongType, ArrayElementOfWrongType) {
  EXPECT_EQ(ErrorOf("[sensor.sim]\nhard_iron_offset_uT = [1.0, \"2\", 3.0]\n"),
            "t.toml:2: sensor.sim.hard_iron_offset_uT: element 2 of 3 must be a number, got "
            "string \"2\"");
}

TEST(WrongType, NumberForArray) {
  EXPECT_EQ(ErrorOf("[calibration.rls]\ninitial_offset_uT = 3\n"),
            "t.toml:2: calibration.rls.initial_offset_uT: must be an array of 3 numbers "
            "[x, y, z], got integer 3");
}

TEST(WrongType, ValueWhereATableBelongs) {
  EXPECT_EQ(ErrorOf("sensor = \"iio\"\n"),
            "t.toml:1: sensor: must be a table ([sensor] with keys source, sim, replay, iio, "
            "i2c, data_ready, faults), got string \"iio\"");
}

TEST(WrongType, TableWhereAValueBelongs) {
  EXPECT_EQ(ErrorOf("[loop.rate_hz]\n"),
            "t.toml:1: loop.rate_hz: must be a number, got table");
}

TEST(WrongType, NonFiniteNumbers) {
  EXPECT_EQ(ErrorOf("[loop]\nrate_hz = nan\n"),
            "t.toml:2: loop.rate_hz: must be in [1, 1000], got nan");
  EXPECT_EQ(ErrorOf("[heading]\ndeclination_deg = -inf\n"),
            "t.toml:2: heading.declination_deg: must be in [-180, 180] (east positive), got -inf");
}

TEST(WrongType, DateForNumber) {
  EXPECT_EQ(ErrorOf("[loop]\nrate_hz = 2024-01-01\n"),
            "t.toml:2: loop.rate_hz: must be a number, got date");
}

// ---- enums -----------------------------------------------------------------

TEST(Enum, BadValueListsTheAllowedOnes) {
  EXPECT_EQ(ErrorOf("[calibration]\nmode = \"kalman\"\n"),
            "t.toml:2: calibration.mode: must be one of \"rls\", \"buffered\", got \"kalman\"");
  EXPECT_EQ(ErrorOf("[sensor]\nsource = \"gps\"\n"),
            "t.toml:2: sensor.source: must be one of \"sim\", \"replay\", \"iio\", \"i2c\", got "
            "\"gps\"");
  EXPECT_EQ(ErrorOf("[log]\nlevel = 3\n"),
            "t.toml:2: log.level: must be one of \"error\", \"warning\", \"info\", \"debug\", got "
            "integer 3");
  EXPECT_EQ(ErrorOf("[sensor.data_ready]\nedge = \"Rising\"\n"),
            "t.toml:2: sensor.data_ready.edge: must be one of \"rising\", \"falling\", \"both\", "
            "got \"Rising\"; did you mean \"rising\"?");
  EXPECT_EQ(ErrorOf("[calibration]\nmode = \"bufferd\"\n"),
            "t.toml:2: calibration.mode: must be one of \"rls\", \"buffered\", got \"bufferd\"; "
            "did you mean \"buffered\"?");
  EXPECT_EQ(ErrorOf("[sensor.iio]\nmode = \"dma\"\n"),
            "t.toml:2: sensor.iio.mode: must be one of \"polled\", \"buffered\", got \"dma\"");
  EXPECT_EQ(ErrorOf("[sensor.replay]\npace = \"slow\"\n"),
            "t.toml:2: sensor.replay.pace: must be one of \"recorded\", \"fast\", got \"slow\"");
}

TEST(Enum, EveryValueIsAccepted) {
  EXPECT_EQ(Parse("[calibration]\nmode = \"buffered\"\n").calibration.mode,
            CalibratorMode::kBuffered);
  EXPECT_EQ(Parse("[sensor]\nsource = \"i2c\"\n").sensor.source, SensorSourceKind::kI2c);
  EXPECT_EQ(Parse("[sensor.iio]\nmode = \"buffered\"\n").sensor.iio.mode, IioMode::kBuffered);
  EXPECT_EQ(Parse("[sensor.data_ready]\nedge = \"both\"\n").sensor.data_ready.edge,
            GpioEdge::kBoth);
  EXPECT_EQ(Parse("[sensor.replay]\npace = \"fast\"\n").sensor.replay.pace, ReplayPace::kFast);
  EXPECT_EQ(Parse("[log]\nlevel = \"debug\"\n").log.level, LogLevel::kDebug);
  EXPECT_EQ(ToString(LogLevel::kWarning), "warning");
  EXPECT_EQ(ToString(SensorSourceKind::kReplay), "replay");
}

TEST(Enum, ChipsAreValidated) {
  EXPECT_EQ(ErrorOf("[sensor.i2c]\nmagnetometer_chip = \"ak8963\"\n"),
            "t.toml:2: sensor.i2c.magnetometer_chip: must be one of \"qmc5883l\", \"hmc5883l\", "
            "\"lis3mdl\", got \"ak8963\"");
  EXPECT_EQ(ErrorOf("[sensor.i2c]\nmagnetometer_chip = \"QMC5883\"\n"),
            "t.toml:2: sensor.i2c.magnetometer_chip: must be one of \"qmc5883l\", \"hmc5883l\", "
            "\"lis3mdl\", got \"QMC5883\"; did you mean \"qmc5883l\"?");
  EXPECT_EQ(ErrorOf("[sensor.i2c]\naccelerometer_chip = \"\"\n"),
            "t.toml:2: sensor.i2c.accelerometer_chip: must be one of \"lis3dh\", \"adxl345\", "
            "\"mpu6050\", got \"\"");
}

// ---- matrices --------------------------------------------------------------

TEST(MountMatrix, NonOrthonormalIsRejected) {
  EXPECT_EQ(ErrorOf("[frames]\nmag_mount_matrix = [[1, 0, 0], [0, 1, 0], [0, 0.5, 1]]\n"),
            "t.toml:2: frames.mag_mount_matrix: must be orthonormal (a rotation or reflection: "
            "M*M^T = I and det = +1 or -1, within 0.001), got M*M^T off I by up to 0.5 and "
            "det = 1.0");
  EXPECT_THAT(ErrorOf("[frames]\naccel_mount_matrix = [[1, 0, 0], [0, 1, 0], [0, 0, 0]]\n"),
              StartsWith("t.toml:2: frames.accel_mount_matrix: must be orthonormal"));
}

TEST(MountMatrix, WrongShapeIsRejected) {
  EXPECT_EQ(ErrorOf("[frames]\nmag_mount_matrix = [[1, 0, 0], [0, 1, 0]]\n"),
            "t.toml:2: frames.mag_mount_matrix: must be a 3x3 matrix: an array of 3 rows, each "
            "an array of 3 numbers, got array of 2 elements");
  EXPECT_EQ(ErrorOf("[frames]\nmag_mount_matrix = [[1, 0, 0], [0, 1], [0, 0, 1]]\n"),
            "t.toml:2: frames.mag_mount_matrix: row 2 must be an array of 3 numbers, got array of "
            "2 elements");
  EXPECT_EQ(ErrorOf("[frames]\nmag_mount_matrix = [[1, 0, 0], [0, 2, 0], [0, 0, 1]]\n"),
            "t.toml:2: frames.mag_mount_matrix: row 2 element 2 of 3 must be in [-1, 1], got 2.0");
}

TEST(MountMatrix, RotationsAndFlipsAreAccepted) {
  // 90° about Z, as a kernel mount matrix would give it.
  const DaemonConfig config =
      Parse("[frames]\nuse_kernel_mount_matrix = false\n"
            "mag_mount_matrix = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]\n"
            "accel_mount_matrix = [[0.7071, -0.7071, 0], [0.7071, 0.7071, 0], [0, 0, -1]]\n");
  EXPECT_FALSE(config.frames.use_kernel_mount_matrix);
  EXPECT_EQ(config.frames.mag_mount_matrix(0, 1), -1.0);
  EXPECT_EQ(config.frames.mag_mount_matrix(1, 0), 1.0);  // rows are rows
  EXPECT_EQ(config.frames.accel_mount_matrix(2, 2), -1.0);
}

TEST(SimSoftIron, MustBeWellConditioned) {
  EXPECT_THAT(ErrorOf("[sensor.sim]\nsoft_iron = [[1, 0, 0], [0, 1, 0], [0, 0, 0.05]]\n"),
              StartsWith("t.toml:2: sensor.sim.soft_iron: must be invertible with a condition "
                         "number of at most 10 (identity = no soft iron), got 20."));
  EXPECT_EQ(Parse("[sensor.sim]\nsoft_iron = [[1.1, 0.05, 0], [0.05, 0.95, 0], [0, 0, 1]]\n")
                .sensor.sim.device.soft_iron(0, 0),
            1.1);
}

// ---- strings ---------------------------------------------------------------

TEST(I2cAddress, ReservedAndTooLarge) {
  EXPECT_EQ(ErrorOf("[sensor.i2c]\nmagnetometer_address = 0x01\n"),
            "t.toml:2: sensor.i2c.magnetometer_address: must be 0 or a 7-bit address in "
            "[0x03, 0x77] (0x00-0x02 are reserved), got 0x01");
  EXPECT_EQ(ErrorOf("[sensor.i2c]\nmagnetometer_address = 0x3c0\n"),
            "t.toml:2: sensor.i2c.magnetometer_address: must be in [0, 0x77] (0 = the chip's "
            "usual address; 7-bit addresses 0x03-0x77), got 0x3c0");
  EXPECT_EQ(ErrorOf("[sensor.i2c]\nmagnetometer_address = \"0x1e\"\n"),
            "t.toml:2: sensor.i2c.magnetometer_address: must be an integer, got string \"0x1e\"");
  EXPECT_EQ(Parse("[sensor.i2c]\nmagnetometer_address = 0x1e\n").sensor.i2c.magnetometer_address,
            0x1e);
}

TEST(LcmUrl, SchemesAndUdpmForm) {
  EXPECT_EQ(ErrorOf("[lcm]\nurl = \"udp://239.255.76.67:7667\"\n"),
            "t.toml:2: lcm.url: must start with an LCM provider: udpm://GROUP:PORT?ttl=N, "
            "mpudpm://, memq://, file://PATH, tcpq://HOST:PORT, got \"udp://239.255.76.67:7667\"");
  EXPECT_THAT(ErrorOf("[lcm]\nurl = \"udpm://192.168.1.5:7667\"\n"),
              StartsWith("t.toml:2: lcm.url: udpm URL must be udpm://GROUP:PORT with GROUP an "
                         "IPv4 multicast address"));
  EXPECT_THAT(ErrorOf("[lcm]\nurl = \"udpm://239.255.76.67:70000\"\n"),
              StartsWith("t.toml:2: lcm.url: udpm URL must be"));
  EXPECT_THAT(ErrorOf("[lcm]\nurl = \"udpm://239.255.76.67\"\n"),
              StartsWith("t.toml:2: lcm.url: udpm URL must be"));
  EXPECT_EQ(ErrorOf("[lcm]\nurl = \"udpm://239.255.76.67:7667?ttl=300\"\n"),
            "t.toml:2: lcm.url: udpm URL option ttl must be in [0, 255] (0 = this host only), got "
            "\"udpm://239.255.76.67:7667?ttl=300\"");
  EXPECT_THAT(ErrorOf("[lcm]\nurl = \"udpm://239.255.76.67:7667 ?ttl=1\"\n"),
              StartsWith("t.toml:2: lcm.url: must not contain spaces"));
  for (const std::string url :
       {"memq://", "file:///tmp/log.lcm?mode=w", "udpm://239.1.2.3:1?ttl=1&recv_buf_size=4096",
        "udpm://", "tcpq://localhost:7700", "mpudpm://"}) {
    // tcpq:// and mpudpm:// cannot keep commands host-only (issue 14).
    const bool enforceable = !url.starts_with("tcpq://") && !url.starts_with("mpudpm://");
    EXPECT_EQ(Parse("[lcm]\nurl = \"" + url + "\"\n" +
                    (enforceable ? "" : "commands = \"authenticated\"\n"))
                  .lcm.url,
              url);
  }
}

TEST(LcmCommands, PolicyThatCannotBeHostOnlyIsRefusedNamingTheLine) {
  EXPECT_THAT(ErrorOf("[lcm]\nurl = \"tcpq://localhost:7700\"\ncommands = \"local\"\n"),
              StartsWith("t.toml:3: lcm.commands: \"local\" cannot be enforced with lcm.url = "
                         "\"tcpq://localhost:7700\""));
  EXPECT_THAT(ErrorOf("[lcm]\n\nurl = \"mpudpm://\"\n"),  // the default "local"
              StartsWith("t.toml:3: lcm.url: \"local\" cannot be enforced"));
  EXPECT_EQ(Parse("[lcm]\nurl = \"tcpq://localhost:7700\"\ncommands = \"off\"\n").lcm.commands,
            CommandPolicy::kOff);
  EXPECT_THAT(ErrorOf("[lcm]\ncommands = \"open\"\n"), StartsWith("t.toml:2: lcm.commands: "));
  EXPECT_THAT(ErrorOf("[lcm]\nstatus_rate_hz = 0.5\ncommands = \"authenticated\"\n"
                      "command_window_s = 2.0\n"),
              StartsWith("t.toml:4: lcm.command_window_s: must be at least two status periods"));
  EXPECT_THAT(ErrorOf("[lcm]\ncommand_key_file = \"command.key\"\n"),
              StartsWith("t.toml:2: lcm.command_key_file: must be an absolute path"));
}

TEST(LcmChannel, NamesMustBePrintableAndDistinct) {
  EXPECT_EQ(ErrorOf("[lcm]\nstatus_channel = \"\"\n"),
            "t.toml:2: lcm.status_channel: must not be empty (an LCM channel name such as "
            "\"COMPASS_HEADING\"), got \"\"");
  EXPECT_EQ(ErrorOf("[lcm]\nstatus_channel = \"MY STATUS\"\n"),
            "t.toml:2: lcm.status_channel: must be printable ASCII without spaces (an LCM channel "
            "name such as \"COMPASS_HEADING\"), got \"MY STATUS\"");
  EXPECT_THAT(ErrorOf("[lcm]\nraw_channel = \"" + std::string(64, 'A') + "\"\n"),
              StartsWith("t.toml:2: lcm.raw_channel: must be at most 63 characters"));
  EXPECT_EQ(ErrorOf("[lcm]\n\nraw_channel = \"COMPASS_HEADING\"\n"),
            "t.toml:3: lcm.raw_channel: the channels must differ (each carries its own message "
            "type), but lcm.heading_channel and lcm.raw_channel are both \"COMPASS_HEADING\"");
}

TEST(Paths, MustBeAbsolute) {
  EXPECT_EQ(ErrorOf("[sensor.iio]\nsysfs_root = \"sys/bus/iio\"\n"),
            "t.toml:2: sensor.iio.sysfs_root: must be an absolute path (starting with /), got "
            "\"sys/bus/iio\"");
  EXPECT_EQ(ErrorOf("[persistence]\nstate_directory = \"state\"\n"),
            "t.toml:2: persistence.state_directory: must be an absolute path (starting with /), "
            "got \"state\"");
  EXPECT_EQ(ErrorOf("[sensor.i2c]\nbus = \"\"\n"),
            "t.toml:2: sensor.i2c.bus: must be an absolute path (starting with /), got \"\"");
  EXPECT_EQ(Parse("[persistence]\nstate_directory = \"/data/compassd\"\n")
                .persistence.state_directory,
            "/data/compassd");
}

TEST(Strings, ControlCharactersAreRejected) {
  EXPECT_EQ(ErrorOf("[sensor.iio]\ntrigger = \"a\\nb\"\n"),
            "t.toml:2: sensor.iio.trigger: must not contain NUL or line breaks, got \"a\\nb\"");
}

// ---- rules across keys -----------------------------------------------------

TEST(CrossKey, FieldRange) {
  EXPECT_EQ(ErrorOf("[calibration.rls]\nfield_min_uT = 30\nfield_max_uT = 25\n"),
            "t.toml:3: calibration.rls.field_max_uT: must be greater than "
            "calibration.rls.field_min_uT (30.0), got 25.0");
  // Only field_min is in the file: the rule is reported at its line.
  EXPECT_EQ(ErrorOf("[calibration.buffered]\nfield_min_uT = 70\n"),
            "t.toml:2: calibration.buffered.field_min_uT: must be less than "
            "calibration.buffered.field_max_uT (67.0), got 70.0");
}

TEST(CrossKey, InitialFieldInsidePlausibleRange) {
  EXPECT_EQ(ErrorOf("[calibration.rls]\ninitial_field_uT = 80\n"),
            "t.toml:2: calibration.rls.initial_field_uT: must lie in the plausible range "
            "[calibration.rls.field_min_uT, calibration.rls.field_max_uT] = [22.0, 67.0], got "
            "80.0");
  EXPECT_EQ(ErrorOf("[calibration.rls]\nfield_min_uT = 50\n"),
            "t.toml:2: calibration.rls.field_min_uT: must not exceed "
            "calibration.rls.initial_field_uT (45.0), got 50.0");
}

TEST(CrossKey, WatermarkAndBackoff) {
  EXPECT_EQ(ErrorOf("[sensor.iio]\nbuffer_length = 8\nwatermark = 16\n"),
            "t.toml:3: sensor.iio.watermark: must not exceed sensor.iio.buffer_length (8), got 16");
  EXPECT_EQ(ErrorOf("[sensor.faults]\nretry_initial_ms = 2000\nretry_max_ms = 1000\n"),
            "t.toml:3: sensor.faults.retry_max_ms: must be at least "
            "sensor.faults.retry_initial_ms (2000), got 1000");
  EXPECT_EQ(ErrorOf("[sensor.faults]\nretry_initial_ms = 8000\n"),
            "t.toml:2: sensor.faults.retry_initial_ms: must not exceed "
            "sensor.faults.retry_max_ms (5000), got 8000");
}

TEST(CrossKey, ReplayNeedsAFile) {
  EXPECT_EQ(ErrorOf("[sensor]\nsource = \"replay\"\n"),
            "t.toml:2: sensor.source: must name the CSV recording to replay when sensor.source = "
            "\"replay\"");
  const DaemonConfig config =
      Parse("[sensor]\nsource = \"replay\"\n[sensor.replay]\nfile = \"/data/walk.csv\"\n");
  EXPECT_EQ(config.sensor.replay.file, "/data/walk.csv");
}

// Rules only the core's Validate() knows (here: spacing below field_min;
// min_fill_fraction · buffer_size >= 4) are reported at the key's line.
TEST(CrossKey, CoreValidatorMessagesNameTheLine) {
  EXPECT_THAT(ErrorOf("[calibration.rls]\n\nmin_sample_spacing_uT = 30\n"),
              StartsWith("t.toml:3: calibration.rls.min_sample_spacing_uT: must"));
  EXPECT_THAT(ErrorOf("[calibration.buffered]\nbuffer_size = 10\nmin_fill_fraction = 0.2\n"),
              StartsWith("t.toml:3: calibration.buffered.min_fill_fraction: "));
  // Each component is in range, the norm is not.
  EXPECT_THAT(ErrorOf("[calibration.rls]\ninitial_offset_uT = [4000, 4000, 0]\n"),
              StartsWith("t.toml:2: calibration.rls.initial_offset_uT: must"));
}

// ---- output ----------------------------------------------------------------

TEST(FormatConfig, RoundTrips) {
  DaemonConfig config;
  config.sensor.source = SensorSourceKind::kIio;
  config.sensor.iio.magnetometer = "lis3mdl \"quoted\" \\ name";
  config.sensor.sim.device.hard_iron_offset_uT = Eigen::Vector3d(0.1, -1e-7, 1234.5678);
  config.sensor.i2c.magnetometer_address = 0x1e;
  config.calibration.rls.forgetting_factor = 0.1 + 0.2;  // not exactly 0.3
  config.calibration.mode = CalibratorMode::kBuffered;
  config.frames.mag_mount_matrix << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  config.realtime.cpu_affinity = 1;
  config.log.level = LogLevel::kDebug;
  const std::string text = FormatConfig(config);
  EXPECT_THAT(text, HasSubstr("magnetometer_address = 0x1e\n"));
  const DaemonConfig back = Parse(text);
  EXPECT_TRUE(ChangedKeys(config, back).empty()) << text;
  EXPECT_EQ(back.calibration.rls.forgetting_factor, 0.1 + 0.2);
  EXPECT_EQ(back.sensor.iio.magnetometer, config.sensor.iio.magnetometer);
}

TEST(ChangedKeys, ListsEveryDifference) {
  DaemonConfig a;
  DaemonConfig b;
  b.lcm.url = "memq://";
  b.realtime.lock_memory = true;
  EXPECT_EQ(ChangedKeys(a, b),
            (std::vector<std::string>{"lcm.url: \"udpm://239.255.76.67:7667?ttl=0\" -> \"memq://\"",
                                      "realtime.lock_memory: false -> true"}));
}

TEST(ConfigKeys, AreUniqueAndDotted) {
  const std::vector<std::string> keys = ConfigKeys();
  EXPECT_GT(keys.size(), 90u);
  std::set<std::string> unique(keys.begin(), keys.end());
  EXPECT_EQ(unique.size(), keys.size());
  for (const std::string& key : keys) EXPECT_NE(key.find('.'), std::string::npos) << key;
}

}  // namespace
}  // namespace compassd
