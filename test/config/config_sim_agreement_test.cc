// The loader's [sensor.sim] ranges and the simulator's own Validate()
// agree: every value the loader accepts at the edges of its ranges builds a
// simulator (a config that passes --check-config never fails at start-up).
#include <string>

#include <gtest/gtest.h>

#include "config/config_loader.h"
#include "sim/handheld_simulator.h"
#include "sim/sim_types.h"

namespace compassd {
namespace {

SimSensorConfig ParseSim(const std::string& table) {
  DaemonConfig config;
  std::string error;
  EXPECT_TRUE(ParseConfigString("[sensor.sim]\n" + table, "t.toml", &config, &error)) << error;
  return config.sensor.sim;
}

void ExpectSimAccepts(const SimSensorConfig& sim) {
  std::string error;
  EXPECT_TRUE(sim.device.Validate(&error)) << error;
  error.clear();
  EXPECT_TRUE(sim.handheld.Validate(&error)) << error;
}

TEST(SimAgreement, DefaultsAreValid) { ExpectSimAccepts(SimSensorConfig{}); }

TEST(SimAgreement, LowerEdges) {
  ExpectSimAccepts(ParseSim(
      "seed = 0\nrate_hz = 0.001\nearth_field_uT = 1\ndip_deg = -90\n"
      "hard_iron_offset_uT = [-2000, -2000, -2000]\nmag_noise_uT = 0\nmag_quantum_uT = 0\n"
      "accel_noise_mps2 = 0\naccel_quantum_mps2 = 0\ngravity_mps2 = 0.001\n"
      "max_tilt_deg = 0\nmagnets_per_minute = 0\nmagnet_peak_uT = 0\nrest_probability = 0\n"));
}

TEST(SimAgreement, UpperEdges) {
  ExpectSimAccepts(ParseSim(
      "seed = 9223372036854775807\nrate_hz = 10000\nearth_field_uT = 200\ndip_deg = 90\n"
      "hard_iron_offset_uT = [2000, 2000, 2000]\nmag_noise_uT = 100\nmag_quantum_uT = 10\n"
      "accel_noise_mps2 = 20\naccel_quantum_mps2 = 1\ngravity_mps2 = 20\n"
      "max_tilt_deg = 80\nmagnets_per_minute = 60\nmagnet_peak_uT = 2000\nrest_probability = 1\n"
      "soft_iron = [[10, 0, 0], [0, 1, 0], [0, 0, 1]]\n"));
}

}  // namespace
}  // namespace compassd
