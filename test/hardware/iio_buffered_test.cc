// Tests of IioSource in buffered mode: buffer/trigger/channel set-up and
// teardown on fake sysfs trees, and end-to-end scan decoding through a FIFO
// standing in for /dev/iio:deviceN (the real character device is exercised
// by the QEMU kernel tests).
#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <thread>

#include "hardware/iio_source.h"
#include "iio_fake_sysfs.h"

namespace compassd {
namespace {

using testing::FakeIioTree;

// Appends `value` as `bytes` bytes in the given order.
void Put(std::vector<uint8_t>* scan, size_t offset, uint64_t value, int bytes, bool big_endian) {
  if (scan->size() < offset + static_cast<size_t>(bytes)) scan->resize(offset + static_cast<size_t>(bytes));
  for (int i = 0; i < bytes; ++i) {
    const uint8_t byte = static_cast<uint8_t>(value >> (8 * i));
    (*scan)[offset + static_cast<size_t>(big_endian ? bytes - 1 - i : i)] = byte;
  }
}

class IioBufferedTest : public ::testing::Test {
 protected:
  IioSourceOptions Options(const std::string& mag, const std::string& accel) const {
    IioSourceOptions options;
    options.magnetometer = mag;
    options.accelerometer = accel;
    options.mode = IioReadMode::kBuffered;
    options.sysfs_root = tree_.sysfs();
    options.dev_root = tree_.dev();
    options.configfs_root = tree_.configfs();
    return options;
  }
  // Opens the writer side of the FIFO (after the source opened the reader).
  void OpenWriter(int index) {
    writer_ = ::open((tree_.dev() + "/iio:device" + std::to_string(index)).c_str(),
                     O_WRONLY | O_NONBLOCK);
    ASSERT_GE(writer_, 0) << std::strerror(errno);
  }
  void WriteScan(const std::vector<uint8_t>& scan) {
    ASSERT_EQ(::write(writer_, scan.data(), scan.size()), static_cast<ssize_t>(scan.size()));
  }
  void TearDown() override {
    if (writer_ >= 0) ::close(writer_);
  }

  FakeIioTree tree_;
  std::string error_;
  int writer_ = -1;
};

TEST_F(IioBufferedTest, OwnTriggerSetUpDecodeAndTeardown) {
  tree_.AddBmc150Magn(0, 0);  // trigger0 "bmc150_magn-dev0"
  tree_.AddMxc4005(1, 0, 0, 512, 1);
  tree_.AddCharDeviceFifo(0);
  IioSourceOptions options = Options("bmc150_magn", "mxc4005");
  options.buffer_length = 32;
  options.sampling_frequency_hz = 25;
  IioSource source(options);
  ASSERT_TRUE(source.Open(&error_)) << error_;

  // Set-up written to sysfs.
  EXPECT_EQ(tree_.Attr(0, "scan_elements/in_magn_x_en"), "1");
  EXPECT_EQ(tree_.Attr(0, "scan_elements/in_magn_z_en"), "1");
  EXPECT_EQ(tree_.Attr(0, "scan_elements/in_timestamp_en"), "1");
  EXPECT_EQ(tree_.Attr(0, "current_timestamp_clock"), "monotonic\n");
  EXPECT_EQ(tree_.Attr(0, "trigger/current_trigger"), "bmc150_magn-dev0");
  EXPECT_EQ(tree_.Attr(0, "buffer/length"), "32");
  EXPECT_EQ(tree_.Attr(0, "buffer/watermark"), "1");
  EXPECT_EQ(tree_.Attr(0, "buffer/enable"), "1");
  EXPECT_EQ(tree_.Attr(0, "in_magn_sampling_frequency"), "25");
  EXPECT_EQ(tree_.Attr(1, "buffer/enable"), "0\n");  // the accelerometer is polled
  EXPECT_DOUBLE_EQ(source.nominal_rate_hz(), 25);
  ASSERT_GE(source.event_fd(), 0);
  EXPECT_EQ(source.event_mask(), POLLIN);

  OpenWriter(0);
  ImuSample sample;
  EXPECT_EQ(source.Read(&sample).status, ReadStatus::kNotReady);

  // bmc150_magn scan: 3 × le:s32 at 0, 4, 8; timestamp at 16; 24 bytes.
  std::vector<uint8_t> scan(24, 0);
  Put(&scan, 0, static_cast<uint32_t>(16000), 4, false);
  Put(&scan, 4, static_cast<uint32_t>(-8000), 4, false);
  Put(&scan, 8, static_cast<uint32_t>(123), 4, false);
  Put(&scan, 16, 5'000'123'456'789ULL, 8, false);
  WriteScan(scan);
  pollfd pfd{source.event_fd(), source.event_mask(), 0};
  ASSERT_EQ(::poll(&pfd, 1, 1000), 1);
  const ReadResult result = source.Read(&sample);
  ASSERT_EQ(result.status, ReadStatus::kOk) << (result.what ? result.what : "");
  EXPECT_NEAR(sample.mag_device_uT.x(), 16000 * 0.000625 * 100, 1e-9);   // 1000 µT
  EXPECT_NEAR(sample.mag_device_uT.y(), -8000 * 0.000625 * 100, 1e-9);
  EXPECT_NEAR(sample.mag_device_uT.z(), 123 * 0.000625 * 100, 1e-9);
  EXPECT_NEAR(sample.accel_device_mps2.z(), 512 * 0.019164, 1e-12);      // polled
  EXPECT_EQ(sample.utime, 5'000'123'456);                                // ns → µs
  EXPECT_EQ(source.Read(&sample).status, ReadStatus::kNotReady);

  // A partial scan is an error, not garbage.
  WriteScan(std::vector<uint8_t>(10, 0));
  EXPECT_EQ(source.Read(&sample).status, ReadStatus::kError);

  source.Close();
  EXPECT_EQ(tree_.Attr(0, "buffer/enable"), "0");
  EXPECT_EQ(tree_.Attr(0, "trigger/current_trigger"), "\n");  // detached again
  EXPECT_EQ(source.event_fd(), -1);
}

TEST_F(IioBufferedTest, ComboDeviceScanWithBigEndianShiftedAccel) {
  // A combo device whose accelerometer is 12-bit left-justified BE (as the
  // mxc4005) and magnetometer LE s16; other channels (temp) are disabled.
  tree_.AddDevice(0, "combo");
  tree_.AddRaw(0, "accel", 0, 0, 0);
  tree_.AddRaw(0, "magn", 0, 0, 0);
  tree_.SetAttr(0, "in_accel_scale", "0.01");
  tree_.SetAttr(0, "in_magn_scale", "0.001");
  tree_.SetAttr(0, "in_mount_matrix", "0, 1, 0; -1, 0, 0; 0, 0, 1");
  tree_.AddBuffer(0, {{"in_accel_x", "be:s12/16>>4", 0},
                      {"in_accel_y", "be:s12/16>>4", 1},
                      {"in_accel_z", "be:s12/16>>4", 2},
                      {"in_temp", "le:s8/8>>0", 3},
                      {"in_magn_x", "le:s16/16>>0", 4},
                      {"in_magn_y", "le:s16/16>>0", 5},
                      {"in_magn_z", "le:s16/16>>0", 6},
                      {"in_timestamp", "le:s64/64>>0", 7}});
  tree_.AddTrigger(3, "combo-dev0", false);
  tree_.AddCharDeviceFifo(0);
  IioSource source(Options("combo", ""));
  ASSERT_TRUE(source.Open(&error_)) << error_;
  EXPECT_EQ(tree_.Attr(0, "scan_elements/in_temp_en"), "0");
  EXPECT_EQ(tree_.Attr(0, "scan_elements/in_accel_y_en"), "1");
  OpenWriter(0);

  // Layout without temp: accel 0,2,4; magn 6,8,10; timestamp 16; 24 bytes.
  std::vector<uint8_t> scan(24, 0);
  Put(&scan, 0, static_cast<uint16_t>(100 << 4), 2, true);
  Put(&scan, 2, static_cast<uint16_t>((-200 & 0xFFF) << 4 | 0xF), 2, true);  // junk low bits
  Put(&scan, 4, static_cast<uint16_t>(981 << 4), 2, true);
  Put(&scan, 6, static_cast<uint16_t>(1000), 2, false);
  Put(&scan, 8, static_cast<uint16_t>(-500), 2, false);
  Put(&scan, 10, static_cast<uint16_t>(250), 2, false);
  Put(&scan, 16, 42'000ULL, 8, false);
  WriteScan(scan);
  ImuSample sample;
  const ReadResult result = source.Read(&sample);
  ASSERT_EQ(result.status, ReadStatus::kOk) << (result.what ? result.what : "");
  // Sensor values then the mount matrix: x' = y, y' = -x.
  EXPECT_NEAR(sample.accel_device_mps2.x(), -2.0, 1e-12);
  EXPECT_NEAR(sample.accel_device_mps2.y(), -1.0, 1e-12);
  EXPECT_NEAR(sample.accel_device_mps2.z(), 9.81, 1e-12);
  EXPECT_NEAR(sample.mag_device_uT.x(), -50.0, 1e-9);
  EXPECT_NEAR(sample.mag_device_uT.y(), -100.0, 1e-9);
  EXPECT_NEAR(sample.mag_device_uT.z(), 25.0, 1e-9);
  EXPECT_EQ(sample.utime, 42);

  // Saturation seen in the scan: accel x at +2047.
  Put(&scan, 0, static_cast<uint16_t>(2047 << 4), 2, true);
  WriteScan(scan);
  const ReadResult saturated = source.Read(&sample);
  EXPECT_EQ(saturated.status, ReadStatus::kRejected);
  EXPECT_NE(std::string(saturated.what).find("accelerometer saturated"), std::string::npos);
}

TEST_F(IioBufferedTest, HrtimerTriggerCreatedThroughConfigfsAndRemoved) {
  tree_.AddHmc5883l(0);  // hmc5843_core.c has no trigger of its own
  tree_.AddMxc4005(1);
  tree_.AddCharDeviceFifo(0);
  IioSourceOptions options = Options("hmc5883l", "mxc4005");
  options.trigger = "hrtimer:compassd";
  options.sampling_frequency_hz = 30;

  // Without configfs / the module: a clear error.
  IioSource without(options);
  EXPECT_FALSE(without.Open(&error_));
  EXPECT_NE(error_.find(tree_.configfs() + "/iio/triggers/hrtimer does not exist (load the "
                                           "module: modprobe iio-trig-hrtimer"),
            std::string::npos)
      << error_;
  EXPECT_EQ(tree_.Attr(0, "buffer/enable"), "0\n");  // nothing left enabled

  // With it. The kernel creates triggerN when the configfs dir is made; the
  // fake tree has it already.
  std::filesystem::create_directories(tree_.configfs() + "/iio/triggers/hrtimer");
  tree_.AddTrigger(2, "compassd", true);
  IioSource source(options);
  ASSERT_TRUE(source.Open(&error_)) << error_;
  EXPECT_TRUE(std::filesystem::is_directory(tree_.configfs() + "/iio/triggers/hrtimer/compassd"));
  EXPECT_EQ(tree_.Read(tree_.sysfs() + "/trigger2/sampling_frequency"), "30");
  EXPECT_EQ(tree_.Attr(0, "trigger/current_trigger"), "compassd");
  EXPECT_EQ(tree_.Attr(0, "in_magn_sampling_frequency"), "30");
  EXPECT_DOUBLE_EQ(source.nominal_rate_hz(), 30);

  OpenWriter(0);
  // hmc5883l scan: 3 × be:s16, timestamp at 8, 16 bytes.
  std::vector<uint8_t> scan(16, 0);
  Put(&scan, 0, static_cast<uint16_t>(-1000), 2, true);
  Put(&scan, 2, static_cast<uint16_t>(2000), 2, true);
  Put(&scan, 4, static_cast<uint16_t>(-4096), 2, true);  // overflow code
  Put(&scan, 8, 7'000ULL, 8, false);
  WriteScan(scan);
  ImuSample sample;
  EXPECT_EQ(source.Read(&sample).status, ReadStatus::kRejected);
  Put(&scan, 4, static_cast<uint16_t>(300), 2, true);
  WriteScan(scan);
  ASSERT_EQ(source.Read(&sample).status, ReadStatus::kOk);
  // kernel scale ×100 (hmc58x3 quirk, iio_source.h) × 100 µT/G.
  EXPECT_NEAR(sample.mag_device_uT.x(), -1000 * 0.000009174 * 100 * 100, 1e-12);
  EXPECT_EQ(sample.utime, 7);

  source.Close();
  EXPECT_FALSE(std::filesystem::exists(tree_.configfs() + "/iio/triggers/hrtimer/compassd"));
  EXPECT_EQ(tree_.Attr(0, "buffer/enable"), "0");
}

TEST_F(IioBufferedTest, SetUpErrorsNameTheFix) {
  tree_.AddHmc5883l(0);
  tree_.AddMxc4005(1);
  tree_.AddTrigger(0, "sysfstrig0", false);
  tree_.AddCharDeviceFifo(0);
  IioSource source(Options("hmc5883l", "mxc4005"));
  EXPECT_FALSE(source.Open(&error_));
  EXPECT_NE(error_.find("('hmc5883l') has no trigger of its own (triggers under " +
                        tree_.sysfs() + ": trigger0 'sysfstrig0'); set [sensor.iio] trigger"),
            std::string::npos)
      << error_;

  IioSourceOptions named = Options("hmc5883l", "mxc4005");
  named.trigger = "nosuch";
  IioSource missing_trigger(named);
  EXPECT_FALSE(missing_trigger.Open(&error_));
  EXPECT_NE(error_.find("no IIO trigger named 'nosuch' under " + tree_.sysfs() +
                        " (found: trigger0 'sysfstrig0')"),
            std::string::npos)
      << error_;

  named.trigger = "sysfstrig0";  // an existing sysfs trigger works
  IioSource with_sysfs_trigger(named);
  ASSERT_TRUE(with_sysfs_trigger.Open(&error_)) << error_;
  EXPECT_EQ(tree_.Attr(0, "trigger/current_trigger"), "sysfstrig0");
  with_sysfs_trigger.Close();

  // Buffer left enabled by a killed program: /dev/iio:device0 opens (nobody
  // holds it), so it is reclaimed, with a note.
  tree_.SetAttr(0, "buffer/enable", "1");
  IioSource stale(named);
  ASSERT_TRUE(stale.Open(&error_)) << error_;
  bool noted = false;
  for (const std::string& note : stale.notes()) noted |= note.find("leftover") != std::string::npos;
  EXPECT_TRUE(noted);
  stale.Close();
  // Enabled and the character device cannot be opened (on a real kernel:
  // EBUSY, another reader): not stolen, in either mode.
  tree_.SetAttr(0, "buffer/enable", "1");
  std::filesystem::remove(tree_.dev() + "/iio:device0");
  IioSource busy(named);
  EXPECT_FALSE(busy.Open(&error_));
  EXPECT_NE(error_.find("is enabled (" + tree_.device_dir(0) + "/buffer/enable = 1) and " +
                        tree_.dev() + "/iio:device0 cannot be opened"),
            std::string::npos)
      << error_;
  named.mode = IioReadMode::kPolled;
  IioSource busy_polled(named);
  EXPECT_FALSE(busy_polled.Open(&error_));
  EXPECT_NE(error_.find("in polled mode its raw attributes would fail with EBUSY"),
            std::string::npos)
      << error_;
  EXPECT_EQ(tree_.Attr(0, "buffer/enable"), "1\n");  // not stolen
  tree_.SetAttr(0, "buffer/enable", "0");
  named.mode = IioReadMode::kBuffered;

  std::filesystem::remove_all(tree_.device_dir(1) + "/scan_elements");
  std::filesystem::remove_all(tree_.device_dir(0) + "/scan_elements");
  IioSource no_buffer(named);
  EXPECT_FALSE(no_buffer.Open(&error_));
  EXPECT_NE(error_.find("has no buffer (no scan_elements or buffer/enable); set [sensor.iio] "
                        "mode = \"polled\""),
            std::string::npos)
      << error_;
}

TEST_F(IioBufferedTest, RepeatedAxisChannelIsRejected) {
  tree_.AddHmc5883l(0);
  tree_.AddMxc4005(1);
  tree_.AddTrigger(0, "t", false);
  tree_.SetAttr(0, "scan_elements/in_magn_x_type", "be:s16/16X3>>0");
  IioSourceOptions options = Options("hmc5883l", "mxc4005");
  options.trigger = "t";
  IioSource source(options);
  EXPECT_FALSE(source.Open(&error_));
  EXPECT_NE(error_.find("in_magn_x_type has repeat 3; compassd expects one value per axis"),
            std::string::npos)
      << error_;
}

TEST_F(IioBufferedTest, DeviceGoneTimeoutAndRecoveryUnderANewIndex) {
  tree_.AddBmc150Magn(0, 0);
  tree_.AddMxc4005(1);
  tree_.AddCharDeviceFifo(0);
  IioSourceOptions options = Options("bmc150_magn", "mxc4005");
  options.buffer_timeout_s = 0.05;
  IioSource source(options);
  ASSERT_TRUE(source.Open(&error_)) << error_;
  OpenWriter(0);
  ImuSample sample;
  EXPECT_EQ(source.Read(&sample).status, ReadStatus::kNotReady);
  std::this_thread::sleep_for(std::chrono::milliseconds(80));
  ReadResult result = source.Read(&sample);
  EXPECT_EQ(result.status, ReadStatus::kError);
  EXPECT_EQ(result.errno_value, ETIMEDOUT);

  // The character device goes away (EOF on the FIFO; ENODEV on real IIO).
  ::close(writer_);
  writer_ = -1;
  result = source.Read(&sample);
  EXPECT_EQ(result.status, ReadStatus::kError);
  EXPECT_EQ(result.errno_value, ENODEV);

  source.Close();
  tree_.RemoveDevice(0);
  std::filesystem::remove(tree_.dev() + "/iio:device0");
  EXPECT_FALSE(source.Open(&error_));
  tree_.AddBmc150Magn(6, 4);
  tree_.AddCharDeviceFifo(6);
  ASSERT_TRUE(source.Open(&error_)) << error_;
  EXPECT_EQ(source.identity().mag_device,
            std::filesystem::canonical(tree_.physical_parent("bmc150_magn")).string());
  EXPECT_EQ(source.event_fd() >= 0, true);
  EXPECT_EQ(tree_.Attr(6, "trigger/current_trigger"), "bmc150_magn-dev6");
  OpenWriter(6);
  std::vector<uint8_t> scan(24, 0);
  Put(&scan, 0, 1, 4, false);
  WriteScan(scan);
  EXPECT_EQ(source.Read(&sample).status, ReadStatus::kOk);
}

}  // namespace
}  // namespace compassd
