// The realtime contract of sensor_source.h: IioSource::Read() must not
// allocate, in polled and buffered mode, on success and on every failure
// path. test/counting_allocator.h counts every global operator new.
#include <fcntl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdlib>

#include "counting_allocator.h"
#include "hardware/iio_source.h"
#include "iio_fake_sysfs.h"


namespace compassd {
namespace {

using testing::FakeIioTree;

uint64_t CountAllocations(IioSource& source, int reads, ReadStatus* last) {
  ImuSample sample;
  const uint64_t before = testing::HeapAllocationCount();
  for (int i = 0; i < reads; ++i) *last = source.Read(&sample).status;
  return testing::HeapAllocationCount() - before;
}

TEST(IioAllocation, CounterWorks) {
  static int* volatile sink = nullptr;
  const uint64_t before = testing::HeapAllocationCount();
  sink = new int(3);
  const uint64_t after = testing::HeapAllocationCount();
  delete sink;
  EXPECT_EQ(after - before, 1u);
}

TEST(IioAllocation, PolledReadDoesNotAllocate) {
  FakeIioTree tree;
  tree.AddHmc5883l(0);
  tree.AddMxc4005(1);
  IioSourceOptions options;
  options.magnetometer = "hmc5883l";
  options.accelerometer = "mxc4005";
  options.sysfs_root = tree.sysfs();
  IioSource source(options);
  std::string error;
  ASSERT_TRUE(source.Open(&error)) << error;
  ReadStatus last{};
  EXPECT_EQ(CountAllocations(source, 100, &last), 0u);
  EXPECT_EQ(last, ReadStatus::kOk);
  tree.SetAttr(0, "in_magn_x_raw", "32767");  // rejected path
  EXPECT_EQ(CountAllocations(source, 10, &last), 0u);
  EXPECT_EQ(last, ReadStatus::kRejected);
  tree.SetAttr(0, "in_magn_x_raw", "garbage");
  EXPECT_EQ(CountAllocations(source, 10, &last), 0u);
  EXPECT_EQ(last, ReadStatus::kRejected);
  tree.RemoveDevice(0);  // error path
  EXPECT_EQ(CountAllocations(source, 10, &last), 0u);
  EXPECT_EQ(last, ReadStatus::kError);
}

TEST(IioAllocation, BufferedReadDoesNotAllocate) {
  FakeIioTree tree;
  tree.AddBmc150Magn(0, 0);
  tree.AddMxc4005(1);
  tree.AddCharDeviceFifo(0);
  IioSourceOptions options;
  options.magnetometer = "bmc150_magn";
  options.accelerometer = "mxc4005";
  options.mode = IioReadMode::kBuffered;
  options.sysfs_root = tree.sysfs();
  options.dev_root = tree.dev();
  IioSource source(options);
  std::string error;
  ASSERT_TRUE(source.Open(&error)) << error;
  const int writer = ::open((tree.dev() + "/iio:device0").c_str(), O_WRONLY | O_NONBLOCK);
  ASSERT_GE(writer, 0);
  const std::vector<uint8_t> scan(24, 1);
  for (int i = 0; i < 50; ++i) ASSERT_EQ(::write(writer, scan.data(), scan.size()), 24);
  ReadStatus last{};
  EXPECT_EQ(CountAllocations(source, 50, &last), 0u);
  EXPECT_EQ(last, ReadStatus::kOk);
  EXPECT_EQ(CountAllocations(source, 5, &last), 0u);  // empty: kNotReady
  EXPECT_EQ(last, ReadStatus::kNotReady);
  ::close(writer);
  EXPECT_EQ(CountAllocations(source, 5, &last), 0u);  // EOF: kError
  EXPECT_EQ(last, ReadStatus::kError);
}

}  // namespace
}  // namespace compassd
