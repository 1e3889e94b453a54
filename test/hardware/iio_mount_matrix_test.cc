// Tests of mount-matrix parsing (format, malformed input).
// Its direction on real samples is tested through IioSource in
// iio_source_test.cc (MountMatrix*).
#include "hardware/iio_mount_matrix.h"

#include <gtest/gtest.h>

namespace compassd {
namespace {

TEST(IioMountMatrix, ParsesKernelFormatRowMajor) {
  Eigen::Matrix3d R;
  std::string error;
  ASSERT_TRUE(ParseIioMountMatrix("0, 1, 0; 1, 0, 0; 0, 0, -1\n", &R, &error)) << error;
  Eigen::Matrix3d expected;
  expected << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  EXPECT_EQ(R, expected);
  ASSERT_TRUE(ParseIioMountMatrix("1,0,0;0,0.866,0.5;0,-0.5,0.866", &R, &error)) << error;
  EXPECT_DOUBLE_EQ(R(1, 2), 0.5);
  EXPECT_DOUBLE_EQ(R(2, 1), -0.5);
  EXPECT_EQ(FormatIioMountMatrix(expected), "0, 1, 0; 1, 0, 0; 0, 0, -1");
}

TEST(IioMountMatrix, RejectsMalformedText) {
  Eigen::Matrix3d R;
  std::string error;
  EXPECT_FALSE(ParseIioMountMatrix("1, 0, 0; 0, 1, 0", &R, &error));
  EXPECT_NE(error.find("must have 3 rows"), std::string::npos) << error;
  EXPECT_FALSE(ParseIioMountMatrix("1, 0; 0, 1, 0; 0, 0, 1", &R, &error));
  EXPECT_NE(error.find("row 1 must have 3 numbers"), std::string::npos) << error;
  EXPECT_FALSE(ParseIioMountMatrix("1, 0, 0; 0, x, 0; 0, 0, 1", &R, &error));
  EXPECT_NE(error.find("'x' (row 2, column 2) is not a number"), std::string::npos) << error;
  EXPECT_FALSE(ParseIioMountMatrix("1, 0, 0; 0, 1,5, 0; 0, 0, 1", &R, &error));
  EXPECT_FALSE(ParseIioMountMatrix("2, 0, 0; 0, 1, 0; 0, 0, 1", &R, &error));
  EXPECT_NE(error.find("is not a rotation"), std::string::npos) << error;
  EXPECT_FALSE(ParseIioMountMatrix("", &R, &error));
}

}  // namespace
}  // namespace compassd
