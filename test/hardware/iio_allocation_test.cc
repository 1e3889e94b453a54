// The realtime contract of sensor_source.h: IioSource::Read() must not
// allocate, in polled and buffered mode, on success and on every failure
// path. operator new is replaced in this binary to count allocations.
#include <fcntl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "hardware/iio_source.h"
#include "iio_fake_sysfs.h"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<int> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return ::operator new(size); }
// The nothrow forms too (std::stable_sort's temporary buffer uses them), so
// that every new pairs with the free() below, also under ASan.
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept {
  return ::operator new(size, tag);
}
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace compassd {
namespace {

using testing::FakeIioTree;

int CountAllocations(IioSource& source, int reads, ReadStatus* last) {
  ImuSample sample;
  g_allocations = 0;
  g_counting = true;
  for (int i = 0; i < reads; ++i) *last = source.Read(&sample).status;
  g_counting = false;
  return g_allocations.load();
}

TEST(IioAllocation, CounterWorks) {
  g_allocations = 0;
  g_counting = true;
  auto* p = new int(3);
  g_counting = false;
  delete p;
  EXPECT_EQ(g_allocations.load(), 1);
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
  EXPECT_EQ(CountAllocations(source, 100, &last), 0);
  EXPECT_EQ(last, ReadStatus::kOk);
  tree.SetAttr(0, "in_magn_x_raw", "32767");  // rejected path
  EXPECT_EQ(CountAllocations(source, 10, &last), 0);
  EXPECT_EQ(last, ReadStatus::kRejected);
  tree.SetAttr(0, "in_magn_x_raw", "garbage");
  EXPECT_EQ(CountAllocations(source, 10, &last), 0);
  EXPECT_EQ(last, ReadStatus::kRejected);
  tree.RemoveDevice(0);  // error path
  EXPECT_EQ(CountAllocations(source, 10, &last), 0);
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
  EXPECT_EQ(CountAllocations(source, 50, &last), 0);
  EXPECT_EQ(last, ReadStatus::kOk);
  EXPECT_EQ(CountAllocations(source, 5, &last), 0);  // empty: kNotReady
  EXPECT_EQ(last, ReadStatus::kNotReady);
  ::close(writer);
  EXPECT_EQ(CountAllocations(source, 5, &last), 0);  // EOF: kError
  EXPECT_EQ(last, ReadStatus::kError);
}

}  // namespace
}  // namespace compassd
