// DataReadyLine / DataReadySource: option checks and error messages (the
// edge-event path itself is tested against gpio-sim in the QEMU VM suite).
#include "hardware/data_ready_source.h"

#include <poll.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "hardware/data_ready_line.h"

namespace compassd {
namespace {

using ::testing::HasSubstr;

TEST(DataReadyOptionsTest, Validate) {
  DataReadyOptions options;
  options.gpio_chip = "gpiochip0";
  std::string error;
  EXPECT_TRUE(options.Validate(&error)) << error;
  options.line = -1;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_EQ(error, "[sensor.data_ready] line = -1 is not a line offset (0..65535; `gpioinfo "
                   "gpiochip0` lists them)");
  options.line = 3;
  options.timeout_ms = 0;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_THAT(error, HasSubstr("[sensor.data_ready] timeout_ms = 0 is out of range (1..60000"));
  options.timeout_ms = 100;
  options.edge = static_cast<DataReadyEdge>(7);
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_THAT(error, HasSubstr("\"rising\", \"falling\" or \"both\""));
}

TEST(DataReadyLineTest, BuiltAgainstTheDetectedLibgpiod) {
  EXPECT_EQ(DataReadyLine::LibraryVersion().substr(0, 11), "libgpiod " COMPASSD_TEST_GPIOD_MAJOR ".");
}

TEST(DataReadyLineTest, NonexistentChipNamesChipAndFix) {
  DataReadyOptions options;
  options.gpio_chip = "gpiochip99";
  options.line = 4;
  std::string error;
  EXPECT_EQ(DataReadyLine::Open(options, &error), nullptr);
  EXPECT_THAT(error, HasSubstr("data-ready GPIO: cannot open GPIO chip 'gpiochip99' "
                               "(/dev/gpiochip99)"));
  EXPECT_THAT(error, HasSubstr("`gpiodetect` lists the chips"));
  options.gpio_chip = "/dev/null";
  EXPECT_EQ(DataReadyLine::Open(options, &error), nullptr);
  EXPECT_THAT(error, HasSubstr("cannot open GPIO chip '/dev/null'"));
}

TEST(DataReadyLineTest, EmptyChipIsNotOpened) {
  DataReadyOptions options;
  std::string error;
  EXPECT_FALSE(options.enabled());
  EXPECT_EQ(DataReadyLine::Open(options, &error), nullptr);
  EXPECT_THAT(error, HasSubstr("no gpio_chip configured"));
}

// A trivial inner source that records Open/Close.
class RecordingSource final : public SensorSource {
 public:
  bool Open(std::string*) override { ++opens; open = true; return true; }
  void Close() noexcept override { open = false; }
  ReadResult Read(ImuSample*) noexcept override { return {ReadStatus::kNotReady, 0, nullptr}; }
  double nominal_rate_hz() const noexcept override { return 42.0; }
  const SensorIdentity& identity() const noexcept override { return identity_; }
  int opens = 0;
  bool open = false;
  SensorIdentity identity_{"iio", "/sys/x", "lis3mdl", "/sys/y", "lis3dh"};
};

TEST(DataReadySourceTest, LineFailureFailsOpenAndClosesTheInnerSource) {
  auto inner = std::make_unique<RecordingSource>();
  RecordingSource* recorder = inner.get();
  DataReadyOptions options;
  options.gpio_chip = "gpiochip99";
  options.timeout_ms = 250;
  DataReadySource source(std::move(inner), options);
  std::string error;
  EXPECT_FALSE(source.Open(&error));
  EXPECT_THAT(error, HasSubstr("gpiochip99"));
  EXPECT_EQ(recorder->opens, 1);
  EXPECT_FALSE(recorder->open);
  // Without a line it forwards to the inner source (timer-driven).
  EXPECT_EQ(source.event_fd(), -1);
  EXPECT_EQ(source.timeout_ms(), 250);
  EXPECT_EQ(source.nominal_rate_hz(), 42.0);
  EXPECT_EQ(source.identity().mag_chip, "lis3mdl");
  ImuSample sample;
  EXPECT_EQ(source.Read(&sample).status, ReadStatus::kNotReady);
  source.AcknowledgeEvent();  // no line: harmless
  EXPECT_EQ(source.edge_count(), 0u);
}

}  // namespace
}  // namespace compassd
