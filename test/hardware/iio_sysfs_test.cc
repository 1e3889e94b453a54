// Tests of the IIO sysfs helpers: C-locale parsing, *_available lists,
// device discovery by name / label / path and its error messages.
#include "hardware/iio_sysfs.h"

#include <gtest/gtest.h>

#include <locale>

#include "iio_fake_sysfs.h"

namespace compassd {
namespace {

using testing::FakeIioTree;

TEST(IioParse, IntegersAsSysfsPrintsThem) {
  int64_t value = 0;
  EXPECT_TRUE(ParseIioInteger("123\n", &value));
  EXPECT_EQ(value, 123);
  EXPECT_TRUE(ParseIioInteger("-4096\n", &value));
  EXPECT_EQ(value, -4096);
  EXPECT_TRUE(ParseIioInteger("  +7 ", &value));
  EXPECT_EQ(value, 7);
  for (const char* bad : {"", "\n", "12abc", "1.5", "0x10", "--1", "1 2", "99999999999999999999"}) {
    EXPECT_FALSE(ParseIioInteger(bad, &value)) << "'" << bad << "'";
  }
}

TEST(IioParse, DoublesInTheCLocaleWhateverTheGlobalLocale) {
  // A global C++ locale with ',' as decimal point (as de_DE would install);
  // std::from_chars must not care.
  struct CommaPunct : std::numpunct<char> {
    char do_decimal_point() const override { return ','; }
  };
  const std::locale previous = std::locale::global(std::locale(std::locale::classic(), new CommaPunct));
  double value = 0;
  EXPECT_TRUE(ParseIioDouble("0.000009174\n", &value));
  EXPECT_DOUBLE_EQ(value, 0.000009174);
  EXPECT_TRUE(ParseIioDouble("75.000000", &value));
  EXPECT_DOUBLE_EQ(value, 75.0);
  EXPECT_TRUE(ParseIioDouble("-0.5", &value));
  EXPECT_DOUBLE_EQ(value, -0.5);
  EXPECT_TRUE(ParseIioDouble("1e-3", &value));
  EXPECT_DOUBLE_EQ(value, 1e-3);
  for (const char* bad : {"", "0,5", "abc", "1.5x", "nan", "inf", "1..2"}) {
    EXPECT_FALSE(ParseIioDouble(bad, &value)) << "'" << bad << "'";
  }
  std::locale::global(previous);
}

TEST(IioParse, AvailableListsAndRanges) {
  std::vector<double> values;
  bool is_range = true;
  ASSERT_TRUE(ParseIioAvailable("0.75 1.5 3 7.5 15 30 75\n", &values, &is_range));
  EXPECT_FALSE(is_range);
  ASSERT_EQ(values.size(), 7u);
  EXPECT_DOUBLE_EQ(ChooseNearestIioValue(values, false, 20), 15);
  EXPECT_DOUBLE_EQ(ChooseNearestIioValue(values, false, 25), 30);
  EXPECT_DOUBLE_EQ(ChooseNearestIioValue(values, false, 1000), 75);
  EXPECT_DOUBLE_EQ(ChooseNearestIioValue(values, false, 0.1), 0.75);

  ASSERT_TRUE(ParseIioAvailable("[1 0.5 100]", &values, &is_range));
  EXPECT_TRUE(is_range);
  EXPECT_DOUBLE_EQ(ChooseNearestIioValue(values, true, 20.2), 20.0);
  EXPECT_DOUBLE_EQ(ChooseNearestIioValue(values, true, 20.3), 20.5);
  EXPECT_DOUBLE_EQ(ChooseNearestIioValue(values, true, 500), 100);
  EXPECT_DOUBLE_EQ(ChooseNearestIioValue(values, true, 0), 1);

  EXPECT_FALSE(ParseIioAvailable("", &values, &is_range));
  EXPECT_FALSE(ParseIioAvailable("1 two 3", &values, &is_range));
  EXPECT_FALSE(ParseIioAvailable("[1 2]", &values, &is_range));
  EXPECT_FALSE(ParseIioAvailable("[1 0 5]", &values, &is_range));
}

TEST(IioParse, FormatRoundTrips) {
  EXPECT_EQ(FormatIioNumber(7.5), "7.5");
  EXPECT_EQ(FormatIioNumber(100), "100");
  EXPECT_EQ(FormatIioNumber(0.75), "0.75");
}

class IioDiscoveryTest : public ::testing::Test {
 protected:
  FakeIioTree tree_;
  IioDeviceInfo device_;
  std::string error_;

  bool Find(const std::string& selector, const char* type = "magn") {
    return FindIioDevice(tree_.sysfs(), selector, type, "magnetometer",
                         "[sensor.iio] magnetometer", &device_, &error_);
  }
};

TEST_F(IioDiscoveryTest, ByNameLabelDirectoryAndPath) {
  tree_.AddMxc4005(0);
  tree_.AddHmc5883l(1);
  tree_.AddDevice(2, "ak8975", "compass");
  tree_.AddRaw(2, "magn", 0, 0, 0);

  ASSERT_TRUE(Find("hmc5883l")) << error_;
  EXPECT_EQ(device_.dir, tree_.device_dir(1));
  EXPECT_EQ(device_.dir_name, "iio:device1");
  EXPECT_EQ(device_.index, 1);
  EXPECT_EQ(device_.name, "hmc5883l");

  ASSERT_TRUE(Find("compass")) << error_;
  EXPECT_EQ(device_.name, "ak8975");
  EXPECT_EQ(device_.label, "compass");

  ASSERT_TRUE(Find("iio:device0")) << error_;
  EXPECT_EQ(device_.name, "mxc4005");

  ASSERT_TRUE(Find(tree_.device_dir(2) + "/")) << error_;
  EXPECT_EQ(device_.name, "ak8975");
  EXPECT_EQ(device_.dir_name, "iio:device2");
}

TEST_F(IioDiscoveryTest, EmptySelectorTakesTheFirstDeviceWithTheChannels) {
  tree_.AddMxc4005(0);
  tree_.AddHmc5883l(3);
  tree_.AddAk8975(5);
  ASSERT_TRUE(Find("", "magn")) << error_;
  EXPECT_EQ(device_.dir_name, "iio:device3");
  ASSERT_TRUE(Find("", "accel")) << error_;
  EXPECT_EQ(device_.dir_name, "iio:device0");
  tree_.RemoveDevice(0);
  EXPECT_FALSE(Find("", "accel"));
  EXPECT_EQ(error_, "no IIO magnetometer (a device with in_accel_x_raw) under " + tree_.sysfs() +
                        " (found: iio:device3 'hmc5883l', iio:device5 'ak8975'); set "
                        "[sensor.iio] magnetometer or load the driver");
}

TEST_F(IioDiscoveryTest, LabelWinsOverName) {
  tree_.AddDevice(0, "hmc5883l");
  tree_.AddDevice(1, "ak8975", "hmc5883l");
  ASSERT_TRUE(Find("hmc5883l")) << error_;
  EXPECT_EQ(device_.dir_name, "iio:device1");
}

TEST_F(IioDiscoveryTest, MissingDeviceNamesWhatWasSearchedAndWhatExists) {
  tree_.AddMxc4005(0);
  EXPECT_FALSE(Find("hmc5883l"));
  EXPECT_EQ(error_, "no IIO device named 'hmc5883l' under " + tree_.sysfs() +
                        " (found: iio:device0 'mxc4005'); check [sensor.iio] magnetometer or "
                        "load the driver");
  tree_.AddDevice(4, "ak09911", "lid");
  EXPECT_FALSE(Find("hmc5883l"));
  EXPECT_NE(error_.find("(found: iio:device0 'mxc4005', iio:device4 'ak09911' (label 'lid'))"),
            std::string::npos)
      << error_;
}

TEST_F(IioDiscoveryTest, MissingPathAndMissingRoot) {
  tree_.AddMxc4005(0);
  EXPECT_FALSE(Find("iio:device7"));
  EXPECT_NE(error_.find(tree_.device_dir(7) + " does not exist (found under " + tree_.sysfs() +
                        ": iio:device0 'mxc4005')"),
            std::string::npos)
      << error_;
  EXPECT_FALSE(FindIioDevice(tree_.sysfs() + "/nonexistent", "hmc5883l", "magn", "magnetometer",
                             "[sensor.iio] magnetometer", &device_, &error_));
  EXPECT_NE(error_.find("cannot list IIO devices in " + tree_.sysfs() + "/nonexistent"),
            std::string::npos)
      << error_;
}

TEST_F(IioDiscoveryTest, TwoDevicesWithTheSameNameAreAnError) {
  tree_.AddHmc5883l(0);
  tree_.AddHmc5883l(2);
  EXPECT_FALSE(Find("hmc5883l"));
  EXPECT_NE(error_.find("2 IIO devices match 'hmc5883l'"), std::string::npos) << error_;
  EXPECT_NE(error_.find("(iio:device0, iio:device2)"), std::string::npos) << error_;
  EXPECT_NE(error_.find("unique label"), std::string::npos) << error_;
}

TEST(IioAttributes, WriteErrorsNameTheFile) {
  FakeIioTree tree;
  std::string error;
  EXPECT_FALSE(WriteIioAttribute(tree.sysfs() + "/missing/attr", "1", &error));
  EXPECT_NE(error.find("cannot write '1' to " + tree.sysfs() + "/missing/attr"),
            std::string::npos)
      << error;
  tree.AddDevice(0, "x");
  tree.SetAttr(0, "scale", "abc");
  double value = 0;
  EXPECT_FALSE(ReadIioDoubleAttribute(tree.device_dir(0) + "/scale", &value, &error));
  EXPECT_EQ(error, tree.device_dir(0) + "/scale contains 'abc', not a number");
}

}  // namespace
}  // namespace compassd
