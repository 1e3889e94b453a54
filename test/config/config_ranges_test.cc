// Out-of-range values for every numeric key of the schema: each must stop
// the load with "FILE:LINE: key: must be in RANGE..., got VALUE". A second
// test makes sure no numeric key is missing from the table.
#include <cctype>
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include "config/config_loader.h"

namespace compassd {
namespace {

struct BadValue {
  std::string key;       // dotted
  std::string value;     // TOML text
  std::string expected;  // what follows "t.toml:2: key: "
};

// Test names and failure messages show the case, not the struct's bytes.
void PrintTo(const BadValue& bad, std::ostream* os) { *os << bad.key << " = " << bad.value; }

// {key, value, message}. Both ends of every bounded range.
const std::vector<BadValue>& BadValues() {
  static const std::vector<BadValue> table = {
      {"sensor.sim.seed", "-1", "must be in [0, 9223372036854775807], got -1"},
      {"sensor.sim.rate_hz", "0", "must be in (0, 10000], got 0.0"},
      {"sensor.sim.rate_hz", "10001", "must be in (0, 10000], got 10001.0"},
      {"sensor.sim.earth_field_uT", "0.5", "must be in [1, 200], got 0.5"},
      {"sensor.sim.earth_field_uT", "201", "must be in [1, 200], got 201.0"},
      {"sensor.sim.dip_deg", "-91", "must be in [-90, 90], got -91.0"},
      {"sensor.sim.dip_deg", "90.5", "must be in [-90, 90], got 90.5"},
      {"sensor.sim.mag_noise_uT", "-0.1", "must be in [0, 100], got -0.1"},
      {"sensor.sim.mag_noise_uT", "101", "must be in [0, 100], got 101.0"},
      {"sensor.sim.mag_quantum_uT", "-1", "must be in [0, 10] (0 = no quantisation), got -1.0"},
      {"sensor.sim.mag_quantum_uT", "11", "must be in [0, 10] (0 = no quantisation), got 11.0"},
      {"sensor.sim.accel_noise_mps2", "-1", "must be in [0, 20], got -1.0"},
      {"sensor.sim.accel_noise_mps2", "21", "must be in [0, 20], got 21.0"},
      {"sensor.sim.accel_quantum_mps2", "-1", "must be in [0, 1] (0 = no quantisation), got -1.0"},
      {"sensor.sim.accel_quantum_mps2", "1.5", "must be in [0, 1] (0 = no quantisation), got 1.5"},
      {"sensor.sim.gravity_mps2", "0", "must be in (0, 20], got 0.0"},
      {"sensor.sim.gravity_mps2", "20.1", "must be in (0, 20], got 20.1"},
      {"sensor.sim.max_tilt_deg", "-1", "must be in [0, 80], got -1.0"},
      {"sensor.sim.max_tilt_deg", "81", "must be in [0, 80], got 81.0"},
      {"sensor.sim.magnets_per_minute", "-1", "must be in [0, 60] (0 = no passing magnets), got -1.0"},
      {"sensor.sim.magnets_per_minute", "61", "must be in [0, 60] (0 = no passing magnets), got 61.0"},
      {"sensor.sim.magnet_peak_uT", "-1", "must be in [0, 2000], got -1.0"},
      {"sensor.sim.magnet_peak_uT", "2001", "must be in [0, 2000], got 2001.0"},
      {"sensor.sim.rest_probability", "-0.1", "must be in [0, 1], got -0.1"},
      {"sensor.sim.rest_probability", "1.1", "must be in [0, 1], got 1.1"},
      {"sensor.iio.sampling_frequency_hz", "-1", "must be in [0, 10000] (0 = leave as is), got -1.0"},
      {"sensor.iio.sampling_frequency_hz", "10001", "must be in [0, 10000] (0 = leave as is), got 10001.0"},
      {"sensor.iio.buffer_length", "0", "must be in [1, 65536], got 0"},
      {"sensor.iio.buffer_length", "65537", "must be in [1, 65536], got 65537"},
      {"sensor.iio.watermark", "0", "must be in [1, 65536], got 0"},
      {"sensor.iio.watermark", "65537", "must be in [1, 65536], got 65537"},
      {"sensor.iio.magnetometer_scale_override", "-0.001",
       "must be in [0, 1] (gauss per count; 0 = the driver's in_magn_scale), got -0.001"},
      {"sensor.iio.magnetometer_scale_override", "1.5",
       "must be in [0, 1] (gauss per count; 0 = the driver's in_magn_scale), got 1.5"},
      {"sensor.i2c.magnetometer_address", "0x78",
       "must be in [0, 0x77] (0 = the chip's usual address; 7-bit addresses 0x03-0x77), got 0x78"},
      {"sensor.i2c.magnetometer_address", "-1",
       "must be in [0, 0x77] (0 = the chip's usual address; 7-bit addresses 0x03-0x77), got -1"},
      {"sensor.i2c.accelerometer_address", "0x80",
       "must be in [0, 0x77] (0 = the chip's usual address; 7-bit addresses 0x03-0x77), got 0x80"},
      {"sensor.i2c.accelerometer_address", "0x02",
       "must be 0 or a 7-bit address in [0x03, 0x77] (0x00-0x02 are reserved), got 0x02"},
      {"sensor.i2c.magnetometer_range_uT", "-1", "must be in [0, 10000] (0 = the driver's default), got -1.0"},
      {"sensor.i2c.magnetometer_range_uT", "10001", "must be in [0, 10000] (0 = the driver's default), got 10001.0"},
      {"sensor.i2c.accelerometer_range_g", "-2", "must be in [0, 64] (0 = the driver's default), got -2.0"},
      {"sensor.i2c.accelerometer_range_g", "65", "must be in [0, 64] (0 = the driver's default), got 65.0"},
      {"sensor.i2c.data_rate_hz", "-1", "must be in [0, 10000] (0 = the driver's default), got -1.0"},
      {"sensor.i2c.data_rate_hz", "20000", "must be in [0, 10000] (0 = the driver's default), got 20000.0"},
      {"sensor.data_ready.line", "-1", "must be in [0, 65535], got -1"},
      {"sensor.data_ready.line", "65536", "must be in [0, 65535], got 65536"},
      {"sensor.data_ready.timeout_ms", "0", "must be in [1, 60000], got 0"},
      {"sensor.data_ready.timeout_ms", "60001", "must be in [1, 60000], got 60001"},
      {"sensor.faults.stuck_after_s", "-1", "must be in [0, 3600] (0 = off), got -1.0"},
      {"sensor.faults.stuck_after_s", "3601", "must be in [0, 3600] (0 = off), got 3601.0"},
      {"sensor.faults.retry_initial_ms", "0", "must be in [1, 600000], got 0"},
      {"sensor.faults.retry_initial_ms", "600001", "must be in [1, 600000], got 600001"},
      {"sensor.faults.retry_max_ms", "0", "must be in [1, 600000], got 0"},
      {"sensor.faults.retry_max_ms", "600001", "must be in [1, 600000], got 600001"},
      {"loop.rate_hz", "0.5", "must be in [1, 1000], got 0.5"},
      {"loop.rate_hz", "1001", "must be in [1, 1000], got 1001.0"},
      {"calibration.rls.forgetting_factor", "0", "must be in (0, 1], got 0.0"},
      {"calibration.rls.forgetting_factor", "1.5", "must be in (0, 1], got 1.5"},
      {"calibration.rls.initial_covariance", "0", "must be in (0, 1000000000000], got 0.0"},
      {"calibration.rls.initial_covariance", "1e13", "must be in (0, 1000000000000], got 1e+13"},
      {"calibration.rls.initial_field_uT", "0", "must be in (0, 1000], got 0.0"},
      {"calibration.rls.initial_field_uT", "1001", "must be in (0, 1000], got 1001.0"},
      {"calibration.rls.field_min_uT", "0", "must be in (0, 1000], got 0.0"},
      {"calibration.rls.field_min_uT", "1001", "must be in (0, 1000], got 1001.0"},
      {"calibration.rls.field_max_uT", "-5", "must be in (0, 1000], got -5.0"},
      {"calibration.rls.field_max_uT", "1001", "must be in (0, 1000], got 1001.0"},
      {"calibration.rls.min_sample_spacing_uT", "-1", "must be in [0, 100], got -1.0"},
      {"calibration.rls.min_sample_spacing_uT", "101", "must be in [0, 100], got 101.0"},
      {"calibration.rls.disturbance_gate_uT", "0", "must be in (0, 1000], got 0.0"},
      {"calibration.rls.disturbance_gate_uT", "1001", "must be in (0, 1000], got 1001.0"},
      {"calibration.rls.relearn_after_s", "-1", "must be in [0, 3600], got -1.0"},
      {"calibration.rls.relearn_after_s", "3601", "must be in [0, 3600], got 3601.0"},
      {"calibration.rls.calibrated_sigma_uT", "0", "must be in (0, 100], got 0.0"},
      {"calibration.rls.calibrated_sigma_uT", "101", "must be in (0, 100], got 101.0"},
      {"calibration.rls.disturbed_hold_s", "-1", "must be in [0, 3600], got -1.0"},
      {"calibration.rls.disturbed_hold_s", "3601", "must be in [0, 3600], got 3601.0"},
      {"calibration.rls.relearn_field_tolerance_uT", "0", "must be in (0, 1000], got 0.0"},
      {"calibration.rls.relearn_field_tolerance_uT", "1001", "must be in (0, 1000], got 1001.0"},
      {"calibration.rls.relearn_min_samples", "3",
       "must be in [4, 1000000] (a sphere has 4 parameters), got 3"},
      {"calibration.rls.relearn_min_samples", "1000001",
       "must be in [4, 1000000] (a sphere has 4 parameters), got 1000001"},
      {"calibration.rls.quarantine_s", "-0.1", "must be in [0, 10], got -0.1"},
      {"calibration.rls.quarantine_s", "11", "must be in [0, 10], got 11.0"},
      {"calibration.buffered.buffer_size", "9", "must be in [10, 100000], got 9"},
      {"calibration.buffered.buffer_size", "100001", "must be in [10, 100000], got 100001"},
      {"calibration.buffered.min_sample_spacing_uT", "-1", "must be in [0, 100], got -1.0"},
      {"calibration.buffered.min_sample_spacing_uT", "101", "must be in [0, 100], got 101.0"},
      {"calibration.buffered.min_fill_fraction", "0", "must be in (0, 1], got 0.0"},
      {"calibration.buffered.min_fill_fraction", "1.01", "must be in (0, 1], got 1.01"},
      {"calibration.buffered.field_min_uT", "0", "must be in (0, 1000], got 0.0"},
      {"calibration.buffered.field_min_uT", "1001", "must be in (0, 1000], got 1001.0"},
      {"calibration.buffered.field_max_uT", "0", "must be in (0, 1000], got 0.0"},
      {"calibration.buffered.field_max_uT", "1001", "must be in (0, 1000], got 1001.0"},
      {"calibration.buffered.disturbance_gate_uT", "0", "must be in (0, 1000], got 0.0"},
      {"calibration.buffered.disturbance_gate_uT", "1001", "must be in (0, 1000], got 1001.0"},
      {"calibration.buffered.disturbed_hold_s", "-1", "must be in [0, 3600], got -1.0"},
      {"calibration.buffered.disturbed_hold_s", "3601", "must be in [0, 3600], got 3601.0"},
      {"calibration.buffered.initial_field_uT", "0", "must be in (0, 1000], got 0.0"},
      {"calibration.buffered.initial_field_uT", "1001", "must be in (0, 1000], got 1001.0"},
      {"heading.declination_deg", "-181", "must be in [-180, 180] (east positive), got -181.0"},
      {"heading.declination_deg", "180.5", "must be in [-180, 180] (east positive), got 180.5"},
      {"heading.vertical_limit_deg", "-1", "must be in [0, 45], got -1.0"},
      {"heading.vertical_limit_deg", "46", "must be in [0, 45], got 46.0"},
      {"heading.free_fall_mps2", "-1", "must be in [0, 9], got -1.0"},
      {"heading.free_fall_mps2", "9.5", "must be in [0, 9], got 9.5"},
      {"heading.accel_tolerance_mps2", "0", "must be in (0, 20], got 0.0"},
      {"heading.accel_tolerance_mps2", "21", "must be in (0, 20], got 21.0"},
      {"heading.gravity_mps2", "9.6", "must be in [9.7, 9.9], got 9.6"},
      {"heading.gravity_mps2", "10", "must be in [9.7, 9.9], got 10.0"},
      {"heading.min_horizontal_field_uT", "-1", "must be in [0, 50], got -1.0"},
      {"heading.latitude_deg", "-90.5", "must be in [-90, 90] (geodetic, north positive), got -90.5"},
      {"heading.latitude_deg", "91", "must be in [-90, 90] (geodetic, north positive), got 91.0"},
      {"heading.longitude_deg", "-181", "must be in [-180, 180] (east positive), got -181.0"},
      {"heading.longitude_deg", "181", "must be in [-180, 180] (east positive), got 181.0"},
      {"heading.altitude_m", "-1001",
       "must be in [-1000, 850000] (above the WGS 84 ellipsoid; the World Magnetic Model's range), "
       "got -1001.0"},
      {"heading.altitude_m", "850001",
       "must be in [-1000, 850000] (above the WGS 84 ellipsoid; the World Magnetic Model's range), "
       "got 850001.0"},
      {"heading.field_tolerance_percent", "-1",
       "must be in [0, 90] (0 = keep the calibrators' field_min_uT / field_max_uT), got -1.0"},
      {"heading.field_tolerance_percent", "91",
       "must be in [0, 90] (0 = keep the calibrators' field_min_uT / field_max_uT), got 91.0"},
      {"heading.inclination_tolerance_deg", "-1",
       "must be in [0, 90] (0 = no inclination check), got -1.0"},
      {"heading.inclination_tolerance_deg", "90.5",
       "must be in [0, 90] (0 = no inclination check), got 90.5"},
      {"heading.min_horizontal_field_uT", "51", "must be in [0, 50], got 51.0"},
      {"calibration.soft_iron.min_coverage", "0", "must be in (0, 1], got 0.0"},
      {"calibration.soft_iron.min_coverage", "1.5", "must be in (0, 1], got 1.5"},
      {"calibration.soft_iron.max_shape_sigma", "0", "must be in (0, 1], got 0.0"},
      {"calibration.soft_iron.max_shape_sigma", "2", "must be in (0, 1], got 2.0"},
      {"calibration.soft_iron.min_f_ratio", "0.5", "must be in [1, 1000000], got 0.5"},
      {"calibration.soft_iron.min_f_ratio", "2e6", "must be in [1, 1000000], got 2e+06"},
      {"calibration.soft_iron.max_condition", "0.5", "must be in [1, 10], got 0.5"},
      {"calibration.soft_iron.max_condition", "11", "must be in [1, 10], got 11.0"},
      {"calibration.soft_iron.refit_interval_samples", "9", "must be in [10, 100000], got 9"},
      {"calibration.soft_iron.refit_interval_samples", "100001",
       "must be in [10, 100000], got 100001"},
      {"calibration.vertical_check.change_uT", "0", "must be in (0, 100], got 0.0"},
      {"calibration.vertical_check.change_uT", "101", "must be in (0, 100], got 101.0"},
      {"calibration.vertical_check.tilt_deg", "0", "must be in (0, 10], got 0.0"},
      {"calibration.vertical_check.tilt_deg", "10.5", "must be in (0, 10], got 10.5"},
      {"calibration.vertical_check.settle_s", "0", "must be in (0, 600], got 0.0"},
      {"calibration.vertical_check.settle_s", "601", "must be in (0, 600], got 601.0"},
      {"heading.filter.angular_accel_dps2", "0", "must be in (0, 100000], got 0.0"},
      {"heading.filter.angular_accel_dps2", "100001", "must be in (0, 100000], got 100001.0"},
      {"heading.filter.mag_noise_uT", "0", "must be in (0, 100], got 0.0"},
      {"heading.filter.mag_noise_uT", "101", "must be in (0, 100], got 101.0"},
      {"heading.filter.accel_noise_mps2", "-0.1", "must be in [0, 20], got -0.1"},
      {"heading.filter.accel_noise_mps2", "21", "must be in [0, 20], got 21.0"},
      {"heading.filter.gate_sigma", "1.5", "must be in [2, 100], got 1.5"},
      {"heading.filter.gate_sigma", "101", "must be in [2, 100], got 101.0"},
      {"heading.filter.max_gap_s", "0", "must be in (0, 3600], got 0.0"},
      {"heading.filter.max_gap_s", "3601", "must be in (0, 3600], got 3601.0"},
      {"lcm.heading_rate_hz", "-1", "must be in [0, 1000] (0 = every sample), got -1.0"},
      {"lcm.heading_rate_hz", "1001", "must be in [0, 1000] (0 = every sample), got 1001.0"},
      {"lcm.calibration_rate_hz", "0", "must be in (0, 100], got 0.0"},
      {"lcm.calibration_rate_hz", "101", "must be in (0, 100], got 101.0"},
      {"lcm.status_rate_hz", "0", "must be in (0, 100], got 0.0"},
      {"lcm.status_rate_hz", "101", "must be in (0, 100], got 101.0"},
      {"lcm.command_window_s", "0.5", "must be in [1, 3600], got 0.5"},
      {"lcm.command_window_s", "3601", "must be in [1, 3600], got 3601.0"},
      {"persistence.save_interval_s", "0.5", "must be in [1, 86400] (flash wear: not below 1), got 0.5"},
      {"persistence.save_interval_s", "86401", "must be in [1, 86400] (flash wear: not below 1), got 86401.0"},
      {"persistence.min_offset_change_uT", "-0.1", "must be in [0, 100], got -0.1"},
      {"persistence.min_offset_change_uT", "101", "must be in [0, 100], got 101.0"},
      {"realtime.sched_fifo_priority", "-1",
       "must be in [0, 99] (0 = off, 1-99 = SCHED_FIFO priority), got -1"},
      {"realtime.sched_fifo_priority", "100",
       "must be in [0, 99] (0 = off, 1-99 = SCHED_FIFO priority), got 100"},
      {"realtime.cpu_affinity", "-2", "must be in [-1, 1023] (-1 = no pinning), got -2"},
      {"realtime.cpu_affinity", "1024", "must be in [-1, 1023] (-1 = no pinning), got 1024"},
      {"log.cpu_cost_interval_s", "-1", "must be in [0, 86400] (0 = never), got -1.0"},
      {"log.cpu_cost_interval_s", "86401", "must be in [0, 86400] (0 = never), got 86401.0"},
      // Vector elements.
      {"sensor.sim.hard_iron_offset_uT", "[0, 2001, 0]",
       "element 2 of 3 must be in [-2000, 2000], got 2001.0"},
      {"calibration.rls.initial_offset_uT", "[-5001, 0, 0]",
       "element 1 of 3 must be in [-5000, 5000], got -5001.0"},
  };
  return table;
}

// "t.toml" with `key = value` in the key's table, at line 2.
std::string Document(const std::string& key, const std::string& value) {
  const size_t dot = key.rfind('.');
  return "[" + key.substr(0, dot) + "]\n" + key.substr(dot + 1) + " = " + value + "\n";
}

class OutOfRange : public ::testing::TestWithParam<BadValue> {};

TEST_P(OutOfRange, StopsWithFileLineKeyAndRange) {
  const BadValue& bad = GetParam();
  DaemonConfig config;
  std::string error;
  EXPECT_FALSE(ParseConfigString(Document(bad.key, bad.value), "t.toml", &config, &error));
  EXPECT_EQ(error, "t.toml:2: " + bad.key + ": " + bad.expected);
}

INSTANTIATE_TEST_SUITE_P(EveryNumericKey, OutOfRange, ::testing::ValuesIn(BadValues()),
                         [](const ::testing::TestParamInfo<BadValue>& param_info) {
                           std::string name = param_info.param.key + "_" +
                                              std::to_string(param_info.index);
                           for (char& ch : name) {
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           }
                           return name;
                         });

// Every key whose value is a number (or an array of numbers, except the
// matrices, which have their own tests) has a row above.
TEST(OutOfRangeTable, CoversEveryNumericKey) {
  const std::string text = FormatConfig(DaemonConfig{});
  const toml::table defaults = toml::parse(std::string_view(text), std::string_view("defaults"));
  std::set<std::string> covered;
  for (const BadValue& bad : BadValues()) covered.insert(bad.key);
  for (const std::string& key : ConfigKeys()) {
    const toml::node_view<const toml::node> node = defaults.at_path(key);
    ASSERT_TRUE(node) << key;
    const bool numeric = node.is_number();
    const bool vector = node.is_array() && node.as_array()->size() == 3 &&
                        (*node.as_array())[0].is_number();
    if (numeric || vector) {
      EXPECT_TRUE(covered.count(key)) << key << " has no out-of-range row";
    }
  }
}

// The bounds themselves are accepted.
TEST(OutOfRangeTable, BoundsAreAccepted) {
  const std::vector<std::pair<std::string, std::string>> good = {
      {"loop.rate_hz", "1"},          {"loop.rate_hz", "1000"},
      {"calibration.rls.forgetting_factor", "1"},
      {"realtime.sched_fifo_priority", "99"}, {"realtime.cpu_affinity", "-1"},
      {"sensor.i2c.magnetometer_address", "0x03"}, {"sensor.i2c.magnetometer_address", "0x77"},
      {"sensor.i2c.accelerometer_address", "0"},  {"heading.declination_deg", "-180"},
      {"persistence.save_interval_s", "1"},
      {"heading.filter.accel_noise_mps2", "0"}, {"heading.filter.gate_sigma", "2"},
  };
  for (const auto& [key, value] : good) {
    DaemonConfig config;
    std::string error;
    EXPECT_TRUE(ParseConfigString(Document(key, value), "t.toml", &config, &error))
        << key << " = " << value << ": " << error;
  }
}

}  // namespace
}  // namespace compassd
