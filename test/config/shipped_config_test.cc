// The shipped config/compassd.toml is the documentation of the config file:
// it must parse to exactly the default-constructed DaemonConfig, name every
// key of the schema, and comment every key. And the schema must cover every
// member of the option structs it maps (so a field added to
// RlsCalibratorOptions & co. cannot silently miss its key).
#include <cstddef>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include "config/config_loader.h"

namespace compassd {
namespace {

const std::string kShippedPath = std::string(COMPASSD_SOURCE_DIR) + "/config/compassd.toml";

std::string ReadShipped() {
  std::ifstream in(kShippedPath);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(ShippedConfig, ParsesToTheDefaults) {
  DaemonConfig config;
  config.loop.rate_hz = 1.0;  // must be overwritten by the defaults
  std::string error;
  ASSERT_TRUE(LoadConfigFile(kShippedPath, &config, &error)) << error;
  EXPECT_EQ(ChangedKeys(DaemonConfig{}, config), std::vector<std::string>{})
      << "config/compassd.toml and the defaults in the structs have drifted apart";
  EXPECT_EQ(FormatConfig(config), FormatConfig(DaemonConfig{}));
}

TEST(ShippedConfig, NamesEveryKeyWithAComment) {
  const std::string text = ReadShipped();
  ASSERT_FALSE(text.empty()) << kShippedPath;
  const toml::table shipped = toml::parse(std::string_view(text), std::string_view(kShippedPath));
  std::vector<std::string> lines;
  std::istringstream stream(text);
  for (std::string line; std::getline(stream, line);) lines.push_back(line);
  for (const std::string& key : ConfigKeys()) {
    const toml::node_view<const toml::node> node = shipped.at_path(key);
    if (!node) {
      ADD_FAILURE() << key << " is missing from config/compassd.toml";
      continue;
    }
    const size_t line = node.node()->source().begin.line;
    ASSERT_GE(line, 1u);
    ASSERT_LE(line, lines.size());
    EXPECT_NE(lines[line - 1].find('#'), std::string::npos)
        << "config/compassd.toml:" << line << ": " << key << " has no comment";
  }
}

TEST(ShippedConfig, SelectsTheSimulatorSoItRunsWithoutHardware) {
  DaemonConfig config;
  std::string error;
  ASSERT_TRUE(LoadConfigFile(kShippedPath, &config, &error)) << error;
  EXPECT_EQ(config.sensor.source, SensorSourceKind::kSim);
}

// ---- every member of the mapped option structs has a key --------------------

// Counts the members of an aggregate: the largest N for which T{x1..xN}
// compiles with arguments convertible to anything.
struct AnyMember {
  template <typename T>
  operator T() const;  // never defined: only used in unevaluated context
};

template <typename T, typename... Args>
constexpr size_t CountMembers() {
  if constexpr (requires { T{Args{}..., AnyMember{}}; }) {
    return CountMembers<T, Args..., AnyMember>();
  } else {
    return sizeof...(Args);
  }
}

size_t KeysUnder(const std::string& prefix) {
  size_t n = 0;
  for (const std::string& key : ConfigKeys()) {
    if (key.starts_with(prefix) && key.find('.', prefix.size()) == std::string::npos) ++n;
  }
  return n;
}

TEST(Schema, CoversEveryMemberOfTheCoreOptionStructs) {
  EXPECT_EQ(KeysUnder("calibration.rls."), CountMembers<RlsCalibratorOptions>())
      << "RlsCalibratorOptions has a member without a [calibration.rls] key";
  EXPECT_EQ(KeysUnder("calibration.buffered."), CountMembers<BufferedCalibratorOptions>())
      << "BufferedCalibratorOptions has a member without a [calibration.buffered] key";
  // [heading] = HeadingOptions (core) + TrueNorthOptions (geomag/true_north.h).
  EXPECT_EQ(KeysUnder("heading."), CountMembers<HeadingOptions>() + CountMembers<TrueNorthOptions>())
      << "HeadingOptions or TrueNorthOptions has a member without a [heading] key";
  EXPECT_EQ(KeysUnder("heading.filter."), CountMembers<HeadingFilterOptions>())
      << "HeadingFilterOptions has a member without a [heading.filter] key";
  EXPECT_EQ(KeysUnder("calibration.soft_iron."), CountMembers<SoftIronOptions>())
      << "SoftIronOptions has a member without a [calibration.soft_iron] key";
  // calibration: mode + the three tables.
  EXPECT_EQ(CountMembers<CalibratorOptions>(), 4u);
}

TEST(Schema, CoversEveryMemberOfTheSimOptionStructs) {
  // [sensor.sim] = SimDeviceOptions (minus start_utime: the daemon stamps
  // samples with CLOCK_MONOTONIC) + HandheldOptions.
  EXPECT_EQ(KeysUnder("sensor.sim."),
            CountMembers<SimDeviceOptions>() - 1 + CountMembers<HandheldOptions>())
      << "SimDeviceOptions or HandheldOptions has a member without a [sensor.sim] key";
}

TEST(Schema, CoversEveryMemberOfTheConfigStructs) {
  EXPECT_EQ(KeysUnder("sensor.replay."), CountMembers<ReplaySensorConfig>());
  EXPECT_EQ(KeysUnder("sensor.iio."), CountMembers<IioSensorConfig>());
  EXPECT_EQ(KeysUnder("sensor.i2c."), CountMembers<I2cSensorConfig>());
  EXPECT_EQ(KeysUnder("sensor.data_ready."), CountMembers<DataReadyConfig>());
  EXPECT_EQ(KeysUnder("sensor.faults."), CountMembers<SensorFaultConfig>());
  EXPECT_EQ(KeysUnder("loop."), CountMembers<LoopConfig>());
  EXPECT_EQ(KeysUnder("frames."), CountMembers<FramesConfig>());
  EXPECT_EQ(KeysUnder("lcm."), CountMembers<LcmConfig>());
  EXPECT_EQ(KeysUnder("persistence."), CountMembers<PersistenceConfig>());
  EXPECT_EQ(KeysUnder("realtime."), CountMembers<RealtimeConfig>());
  EXPECT_EQ(KeysUnder("log."), CountMembers<LogConfig>());
}

}  // namespace
}  // namespace compassd
