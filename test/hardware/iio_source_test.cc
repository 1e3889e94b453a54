// Tests of IioSource in polled mode on fake sysfs trees laid out like the
// real drivers: discovery, SI conversion (shared/per-axis scale and offset),
// mount matrices (every spelling, the ABI's direction), sampling-frequency
// choice, parse errors, saturation, and a device vanishing and coming back
// under a new index.
#include "hardware/iio_source.h"

#include <fcntl.h>
#include <sys/stat.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <filesystem>

#include "iio_fake_sysfs.h"

namespace compassd {
namespace {

using testing::FakeIioTree;

// The hmc5883l fake prints the kernel's 0.000009174 (hmc5843_core.c,
// 10^7/gain nano); IioSource corrects it ×100 to the data sheet's 1/1090 G.
constexpr double kHmc5883lScaleG = 0.000009174 * 100;

class IioPolledTest : public ::testing::Test {
 protected:
  IioSourceOptions Options(const std::string& mag, const std::string& accel) const {
    IioSourceOptions options;
    options.magnetometer = mag;
    options.accelerometer = accel;
    options.sysfs_root = tree_.sysfs();
    options.dev_root = tree_.dev();
    options.configfs_root = tree_.configfs();
    return options;
  }
  std::unique_ptr<IioSource> OpenSource(const IioSourceOptions& options) {
    auto source = std::make_unique<IioSource>(options);
    EXPECT_TRUE(source->Open(&error_)) << error_;
    return source;
  }
  ImuSample ReadOk(IioSource& source) {
    ImuSample sample;
    const ReadResult result = source.Read(&sample);
    EXPECT_EQ(result.status, ReadStatus::kOk) << (result.what ? result.what : "");
    return sample;
  }

  FakeIioTree tree_;
  std::string error_;
};

TEST_F(IioPolledTest, SeparateDevicesSharedScaleInMicroteslaAndMps2) {
  tree_.AddMxc4005(0, 10, -20, 512);
  tree_.AddHmc5883l(1, 1000, -2000, 3000);
  auto source = OpenSource(Options("hmc5883l", "mxc4005"));
  ASSERT_TRUE(source);
  const ImuSample sample = ReadOk(*source);
  // (raw + 0) × 0.0009174 G (kernel value ×100, the hmc58x3 quirk) × 100 µT/G.
  EXPECT_NEAR(sample.mag_device_uT.x(), 1000 * kHmc5883lScaleG * 100, 1e-12);
  EXPECT_NEAR(sample.mag_device_uT.y(), -2000 * kHmc5883lScaleG * 100, 1e-12);
  EXPECT_NEAR(sample.mag_device_uT.z(), 3000 * kHmc5883lScaleG * 100, 1e-12);
  EXPECT_NEAR(sample.accel_device_mps2.x(), 10 * 0.019164, 1e-12);
  EXPECT_NEAR(sample.accel_device_mps2.z(), 512 * 0.019164, 1e-12);
  EXPECT_GT(sample.utime, 0);
  EXPECT_EQ(source->event_fd(), -1);

  const SensorIdentity& id = source->identity();
  EXPECT_EQ(id.source, "iio");
  // The physical device (the symlink's target's parent), not iio:device1.
  EXPECT_EQ(id.mag_device, std::filesystem::canonical(tree_.physical_parent("hmc5883l")).string());
  EXPECT_EQ(id.mag_chip, "hmc5883l");
  EXPECT_EQ(id.accel_device, std::filesystem::canonical(tree_.physical_parent("mxc4005")).string());
  EXPECT_EQ(id.accel_chip, "mxc4005");
  EXPECT_DOUBLE_EQ(source->nominal_rate_hz(), 15.0);  // left as is

  // New values are picked up by the kept-open descriptors (pread at 0).
  tree_.AddRaw(1, "magn", 1, 2, 3);
  const ImuSample next = ReadOk(*source);
  EXPECT_NEAR(next.mag_device_uT.z(), 3 * kHmc5883lScaleG * 100, 1e-12);
}

// The hmc5843 driver's in_magn_scale is 100× smaller than the ABI's Gauss
// per count (hmc5843_core.c regval_to_nanoscale = 10^7/gain). A 49 µT field
// at the HMC5883L default gain (1090 LSB/G: 534 counts) must come out as
// 49 µT, inside the 22–67 µT the calibrator accepts, not 0.49 µT; the
// correction is reported once in the notes; other drivers are left alone.
TEST_F(IioPolledTest, Hmc58x3KernelScaleCorrectedToGaussPerCount) {
  tree_.AddMxc4005(0);
  tree_.AddHmc5883l(1, 300, -200, 400);  // |raw| = 538.5 counts
  tree_.AddMag3110(2);
  auto source = OpenSource(Options("hmc5883l", "mxc4005"));
  ASSERT_TRUE(source);
  const double field_uT = ReadOk(*source).mag_device_uT.norm();
  EXPECT_NEAR(field_uT, 538.5165 / 1090.0 * 100.0, 0.01);
  EXPECT_GE(field_uT, 22.0);
  EXPECT_LE(field_uT, 67.0);
  int quirk_notes = 0;
  for (const std::string& note : source->notes()) {
    if (note.find("hmc5883l: kernel in_magn_scale is 1/100 of Gauss per count") == 0) {
      ++quirk_notes;
      EXPECT_NE(note.find("(0.000009174); corrected ×100 to 0.0009174 G per count"),
                std::string::npos)
          << note;
    }
  }
  EXPECT_EQ(quirk_notes, 1);

  // Every member of the family, one Open() each; a driver outside the table
  // (mag3110, already in Gauss per count) is untouched.
  for (const char* chip : {"hmc5843", "hmc5883", "hmc5983"}) {
    tree_.SetAttr(1, "name", chip);
    auto member = OpenSource(Options(chip, "mxc4005"));
    ASSERT_TRUE(member);
    EXPECT_NEAR(ReadOk(*member).mag_device_uT.z(), 400 * kHmc5883lScaleG * 100, 1e-9) << chip;
  }
  auto mag3110 = OpenSource(Options("mag3110", "mxc4005"));
  ASSERT_TRUE(mag3110);
  EXPECT_NEAR(ReadOk(*mag3110).mag_device_uT.z(), 3 * 0.001 * 100, 1e-12);
  for (const std::string& note : mag3110->notes()) {
    EXPECT_EQ(note.find("corrected"), std::string::npos) << note;
  }
}

// [sensor.iio] magnetometer_scale_override replaces the driver's scale (and
// the quirk correction) on every axis; out of [0, 1] is an option error.
TEST_F(IioPolledTest, MagnetometerScaleOverrideReplacesTheDriversScale) {
  tree_.AddMxc4005(0);
  tree_.AddHmc5883l(1, 300, -200, 400);
  IioSourceOptions options = Options("hmc5883l", "mxc4005");
  options.magnetometer_scale_override_G = 0.001;
  auto source = OpenSource(options);
  ASSERT_TRUE(source);
  const ImuSample sample = ReadOk(*source);
  EXPECT_NEAR(sample.mag_device_uT.x(), 300 * 0.001 * 100, 1e-12);
  EXPECT_NEAR(sample.mag_device_uT.z(), 400 * 0.001 * 100, 1e-12);
  bool noted = false;
  for (const std::string& note : source->notes()) {
    EXPECT_EQ(note.find("corrected"), std::string::npos) << note;
    noted = noted || note == "magnetometer scale 0.001 G per count from [sensor.iio] "
                             "magnetometer_scale_override (driver's in_magn_scale ignored)";
  }
  EXPECT_TRUE(noted);

  for (const double bad : {-0.001, 1.5, std::nan("")}) {
    options.magnetometer_scale_override_G = bad;
    EXPECT_EQ(options.Validate(),
              "[sensor.iio] magnetometer_scale_override must be in [0, 1] gauss per count (0 = "
              "the driver's in_magn_scale)");
  }
}

TEST_F(IioPolledTest, PerAxisScaleAndOffsets) {
  tree_.AddAk8975(0);
  tree_.AddMxc4005(1);
  tree_.SetAttr(0, "in_magn_offset", "5");           // shared
  tree_.SetAttr(0, "in_magn_z_offset", "-2.5");      // per-axis wins
  tree_.SetAttr(1, "in_accel_y_scale", "0.5");       // per-axis wins over shared
  tree_.AddRaw(1, "accel", 1, 2, 3);
  auto source = OpenSource(Options("ak8975", "mxc4005"));
  ASSERT_TRUE(source);
  const ImuSample sample = ReadOk(*source);
  EXPECT_NEAR(sample.mag_device_uT.x(), (10 + 5) * 0.003 * 100, 1e-9);
  EXPECT_NEAR(sample.mag_device_uT.y(), (20 + 5) * 0.0029 * 100, 1e-9);
  EXPECT_NEAR(sample.mag_device_uT.z(), (30 - 2.5) * 0.0031 * 100, 1e-9);
  EXPECT_NEAR(sample.accel_device_mps2.x(), 1 * 0.019164, 1e-12);
  EXPECT_NEAR(sample.accel_device_mps2.y(), 2 * 0.5, 1e-12);
}

TEST_F(IioPolledTest, ComboDeviceServesBoth) {
  tree_.AddCombo(2);
  auto source = OpenSource(Options("fxos8700", ""));
  ASSERT_TRUE(source);
  const ImuSample sample = ReadOk(*source);
  EXPECT_NEAR(sample.accel_device_mps2.z(), 4096 * 0.002394, 1e-12);
  EXPECT_NEAR(sample.mag_device_uT.x(), 50 * 0.001 * 100, 1e-12);
  EXPECT_EQ(source->identity().accel_device, source->identity().mag_device);
}

TEST_F(IioPolledTest, MissingDevicesAndChannelsExplainTheFix) {
  tree_.AddMxc4005(0);
  IioSource source(Options("hmc5883l", "mxc4005"));
  EXPECT_FALSE(source.Open(&error_));
  EXPECT_EQ(error_, "no IIO device named 'hmc5883l' under " + tree_.sysfs() +
                        " (found: iio:device0 'mxc4005'); check [sensor.iio] magnetometer or "
                        "load the driver");
  ImuSample sample;
  EXPECT_EQ(source.Read(&sample).status, ReadStatus::kError);

  tree_.AddHmc5883l(1);
  IioSource no_accel(Options("hmc5883l", ""));  // hmc5883l has no accel; mxc4005 is found
  ASSERT_TRUE(no_accel.Open(&error_)) << error_;
  EXPECT_EQ(no_accel.identity().accel_chip, "mxc4005");
  tree_.RemoveDevice(0);
  EXPECT_FALSE(no_accel.Open(&error_));
  EXPECT_NE(error_.find("no IIO accelerometer (a device with in_accel_x_raw)"),
            std::string::npos)
      << error_;

  tree_.AddMxc4005(0);
  IioSource wrong_type(Options("mxc4005", "mxc4005"));
  EXPECT_FALSE(wrong_type.Open(&error_));
  EXPECT_NE(error_.find("('mxc4005') has no in_magn_x_raw (raw channels: in_accel_x_raw, "
                        "in_accel_y_raw, in_accel_z_raw); it is not a 3-axis magnetometer"),
            std::string::npos)
      << error_;

  std::filesystem::remove(tree_.device_dir(1) + "/in_magn_scale");
  IioSource no_scale(Options("hmc5883l", "mxc4005"));
  EXPECT_FALSE(no_scale.Open(&error_));
  EXPECT_NE(error_.find("has neither in_magn_x_scale nor in_magn_scale"), std::string::npos)
      << error_;
}

TEST_F(IioPolledTest, GarbageValuesGiveClearErrors) {
  tree_.AddHmc5883l(0);
  tree_.AddMxc4005(1);
  struct Case {
    const char* file;
    const char* value;
    const char* expected;
  };
  for (const Case& c :
       {Case{"in_magn_scale", "0,000009174", "in_magn_scale contains '0,000009174', not a number"},
        Case{"in_magn_scale", "-0.1", "a scale must be positive"},
        Case{"in_magn_offset", "five", "in_magn_offset contains 'five', not a number"},
        Case{"in_mount_matrix", "1, 0, 0; 0, 1, 0", "in_mount_matrix: mount matrix '1, 0, 0; 0, 1, 0' must have 3 rows"},
        Case{"scan_elements/in_magn_x_type", "le:s16", "in_magn_x_type: scan element type 'le:s16'"},
        Case{"scan_elements/in_magn_y_index", "one", "in_magn_y_index contains 'one', not a scan index"}}) {
    FakeIioTree tree;
    tree.AddHmc5883l(0);
    tree.AddMxc4005(1);
    tree.SetAttr(0, c.file, c.value);
    IioSourceOptions options = Options("hmc5883l", "mxc4005");
    options.sysfs_root = tree.sysfs();
    IioSource source(options);
    EXPECT_FALSE(source.Open(&error_)) << c.file;
    EXPECT_NE(error_.find(c.expected), std::string::npos) << error_;
    EXPECT_NE(error_.find(tree.device_dir(0)), std::string::npos) << error_;
  }

  // A raw value that is not a number at read time: rejected, not an error.
  auto source = OpenSource(Options("hmc5883l", "mxc4005"));
  ASSERT_TRUE(source);
  tree_.SetAttr(0, "in_magn_y_raw", "12x");
  ImuSample sample;
  ReadResult result = source->Read(&sample);
  EXPECT_EQ(result.status, ReadStatus::kRejected);
  EXPECT_STREQ(result.what, "IIO *_raw attribute is not an integer");
  tree_.Write(tree_.device_dir(0) + "/in_magn_y_raw", "");
  result = source->Read(&sample);
  EXPECT_EQ(result.status, ReadStatus::kError);
  EXPECT_EQ(result.errno_value, ENODATA);
}

TEST_F(IioPolledTest, SaturationIsRejected) {
  tree_.AddHmc5883l(0);
  tree_.AddMxc4005(1);
  auto source = OpenSource(Options("hmc5883l", "mxc4005"));
  ASSERT_TRUE(source);
  ImuSample sample;
  struct Case {
    int device;
    const char* type;
    int value;
    ReadStatus status;
  };
  for (const Case& c : {Case{0, "magn", 32767, ReadStatus::kRejected},   // s16 limit
                        Case{0, "magn", -32768, ReadStatus::kRejected},
                        Case{0, "magn", -4096, ReadStatus::kRejected},   // HMC overflow code
                        Case{0, "magn", -4095, ReadStatus::kOk},
                        Case{1, "accel", 2047, ReadStatus::kRejected},   // s12 limit
                        Case{1, "accel", -2048, ReadStatus::kRejected},
                        Case{1, "accel", 2046, ReadStatus::kOk}}) {
    tree_.AddHmc5883l(0);
    tree_.AddRaw(1, "accel", 0, 0, 512);
    tree_.AddRaw(c.device, c.type, 0, c.value, 0);
    const ReadResult result = source->Read(&sample);
    EXPECT_EQ(result.status, c.status) << c.type << " " << c.value;
    if (c.status == ReadStatus::kRejected) {
      EXPECT_NE(std::string(result.what).find("saturated"), std::string::npos);
    }
  }
}

TEST_F(IioPolledTest, ChoosesTheNearestAvailableSamplingFrequency) {
  tree_.AddHmc5883l(0);
  tree_.AddMxc4005(1);
  std::vector<std::string> log;
  IioSourceOptions options = Options("hmc5883l", "mxc4005");
  options.sampling_frequency_hz = 20;
  options.log = [&](const std::string& line) { log.push_back(line); };
  auto source = OpenSource(options);
  ASSERT_TRUE(source);
  // hmc5883l offers 0.75 1.5 3 7.5 15 30 75: 15 is nearest to 20; written to
  // in_magn_sampling_frequency (shared by type in hmc5843_core.c).
  EXPECT_EQ(tree_.Attr(0, "in_magn_sampling_frequency"), "15");
  EXPECT_DOUBLE_EQ(source->nominal_rate_hz(), 15);
  bool reported = false;
  for (const std::string& line : log) {
    reported |= line.find("in_magn_sampling_frequency = 15 Hz (asked 20 Hz; available: 0.75 1.5 "
                          "3 7.5 15 30 75)") != std::string::npos;
  }
  EXPECT_TRUE(reported);

  // st_magn: sampling_frequency shared by all.
  tree_.AddLis3mdl(2);
  options.magnetometer = "lis3mdl";
  options.sampling_frequency_hz = 50;
  source = OpenSource(options);
  EXPECT_EQ(tree_.Attr(2, "sampling_frequency"), "40");
  // mag3110: the list printed as "80.000000 40.000000 ...".
  tree_.AddMag3110(3);
  options.magnetometer = "mag3110";
  options.sampling_frequency_hz = 100;
  source = OpenSource(options);
  EXPECT_EQ(tree_.Attr(3, "in_magn_sampling_frequency"), "80");
  // ak8975 has no sampling frequency: not an error, a note.
  tree_.AddAk8975(4);
  options.magnetometer = "ak8975";
  source = OpenSource(options);
  ASSERT_TRUE(source);
  EXPECT_NE(source->notes().back().find("no sampling_frequency attribute"), std::string::npos);
  // A broken available list is an error naming it.
  tree_.SetAttr(0, "sampling_frequency_available", "fast slow");
  options.magnetometer = "hmc5883l";
  IioSource broken(options);
  EXPECT_FALSE(broken.Open(&error_));
  EXPECT_EQ(error_, tree_.device_dir(0) +
                        "/sampling_frequency_available contains 'fast slow', not a list of "
                        "frequencies");
}

// The ABI: v_board = M · v_chip with M's rows as printed. This matrix maps
// chip X to board -Y, chip Y to board +X (a chip rotated by 90° about Z).
constexpr const char* kRotZ = "0, 1, 0; -1, 0, 0; 0, 0, 1";

TEST_F(IioPolledTest, MountMatrixEverySpellingAndItsDirection) {
  struct Case {
    const char* mag_attribute;    // nullptr = none
    const char* accel_attribute;
  };
  for (const Case& c : {Case{"in_mount_matrix", "in_mount_matrix"},
                        Case{"mount_matrix", "mount_matrix"},
                        Case{"in_magn_mount_matrix", "in_accel_mount_matrix"}}) {
    FakeIioTree tree;
    tree.AddDevice(0, "combo");
    tree.AddRaw(0, "magn", 1000, 0, 0);   // chip +X
    tree.AddRaw(0, "accel", 0, 100, 0);   // chip +Y
    tree.SetAttr(0, "in_magn_scale", "0.001");
    tree.SetAttr(0, "in_accel_scale", "0.1");
    tree.SetAttr(0, c.mag_attribute, kRotZ);
    tree.SetAttr(0, c.accel_attribute, kRotZ);
    IioSourceOptions options = Options("combo", "");
    options.sysfs_root = tree.sysfs();
    IioSource source(options);
    ASSERT_TRUE(source.Open(&error_)) << error_;
    const ImuSample sample = ReadOk(source);
    EXPECT_TRUE(sample.mag_device_uT.isApprox(Eigen::Vector3d(0, -100, 0)))
        << c.mag_attribute << ": " << sample.mag_device_uT.transpose();
    EXPECT_TRUE(sample.accel_device_mps2.isApprox(Eigen::Vector3d(10, 0, 0)))
        << c.accel_attribute << ": " << sample.accel_device_mps2.transpose();
  }
}

TEST_F(IioPolledTest, TypedMountMatrixWinsAndKernelMatrixCanBeIgnored) {
  tree_.AddCombo(0);
  tree_.AddRaw(0, "magn", 1000, 0, 0);
  tree_.SetAttr(0, "in_mount_matrix", "1, 0, 0; 0, 1, 0; 0, 0, 1");
  tree_.SetAttr(0, "in_magn_mount_matrix", "-1, 0, 0; 0, -1, 0; 0, 0, 1");
  IioSourceOptions options = Options("fxos8700", "");
  auto source = OpenSource(options);
  ASSERT_TRUE(source);
  EXPECT_NEAR(ReadOk(*source).mag_device_uT.x(), -100.0, 1e-9);
  EXPECT_TRUE(source->R_device_accel().isIdentity());

  options.use_kernel_mount_matrix = false;
  source = OpenSource(options);
  ASSERT_TRUE(source);
  EXPECT_NEAR(ReadOk(*source).mag_device_uT.x(), 100.0, 1e-9);
}

TEST_F(IioPolledTest, DeviceVanishesAndComesBackUnderANewIndex) {
  tree_.AddHmc5883l(0);
  tree_.AddMxc4005(1);
  IioSource source(Options("hmc5883l", "mxc4005"));
  ASSERT_TRUE(source.Open(&error_)) << error_;
  ReadOk(source);
  const SensorIdentity before = source.identity();

  tree_.RemoveDevice(0);  // driver unbound: its directory disappears
  ImuSample sample;
  ReadResult result = source.Read(&sample);
  EXPECT_EQ(result.status, ReadStatus::kError);
  EXPECT_EQ(result.errno_value, ENODEV);
  ASSERT_NE(result.what, nullptr);

  source.Close();
  EXPECT_FALSE(source.Open(&error_));
  EXPECT_NE(error_.find("no IIO device named 'hmc5883l'"), std::string::npos) << error_;

  tree_.AddHmc5883l(4, 7, 8, 9);  // re-bound: a new index
  ASSERT_TRUE(source.Open(&error_)) << error_;
  // Same physical device, so the same identity: the saved calibration still
  // applies; the notes name the new directory.
  EXPECT_EQ(source.identity(), before);
  EXPECT_NE(source.notes().front().find(tree_.device_dir(4)), std::string::npos);
  EXPECT_NEAR(ReadOk(source).mag_device_uT.z(), 9 * kHmc5883lScaleG * 100, 1e-12);

  // The accelerometer vanishing is noticed too.
  tree_.RemoveDevice(1);
  result = source.Read(&sample);
  EXPECT_EQ(result.status, ReadStatus::kError);
  EXPECT_EQ(result.errno_value, ENODEV);
}

TEST_F(IioPolledTest, FailingReadReportsErrno) {
  tree_.AddHmc5883l(0);
  tree_.AddMxc4005(1);
  // A raw attribute that cannot be pread (a FIFO: ESPIPE) stands in for an
  // attribute whose read fails in the driver (EIO/ENXIO on real sysfs).
  const std::string raw = tree_.device_dir(0) + "/in_magn_y_raw";
  std::filesystem::remove(raw);
  ASSERT_EQ(::mkfifo(raw.c_str(), 0600), 0);
  const int keep_open = ::open(raw.c_str(), O_RDWR | O_NONBLOCK);  // so open() does not block
  IioSource source(Options("hmc5883l", "mxc4005"));
  ASSERT_TRUE(source.Open(&error_)) << error_;
  ImuSample sample;
  const ReadResult result = source.Read(&sample);
  EXPECT_EQ(result.status, ReadStatus::kError);
  EXPECT_EQ(result.errno_value, ESPIPE);
  EXPECT_STREQ(result.what, "pread of an IIO *_raw attribute failed");
  ::close(keep_open);
}

TEST(IioSourceFactory, ValidatesOptions) {
  std::string error;
  IioSourceOptions options;
  options.watermark = 100;
  options.buffer_length = 64;
  EXPECT_EQ(MakeIioSource(options, &error), nullptr);
  EXPECT_EQ(error, "[sensor.iio] watermark must be between 1 and buffer_length (64)");
  options.watermark = 1;
  options.sampling_frequency_hz = -1;
  EXPECT_EQ(MakeIioSource(options, &error), nullptr);
  EXPECT_NE(error.find("sampling_frequency_hz"), std::string::npos);
  options.sampling_frequency_hz = 10;
  EXPECT_NE(MakeIioSource(options, &error), nullptr);
}

}  // namespace
}  // namespace compassd
