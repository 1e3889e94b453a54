// compassd tests — a counting global allocator, for the tests that prove a
// realtime path (calibrator update, sensor Read(), the loop's Step()) makes
// no heap allocation.
//
// Linking the object library `compassd_counting_allocator` into a test binary
// replaces every form of the global operator new and delete (plain, array,
// nothrow, aligned; sized and unsized delete) with a matched malloc/free pair
// that counts each allocation, from any thread. A test takes the count
// before and after the code under test:
//
//     const uint64_t before = compassd::testing::HeapAllocationCount();
//     calibrator.AddSample(t, m);
//     EXPECT_EQ(compassd::testing::HeapAllocationCount() - before, 0u);
#ifndef COMPASSD_TEST_COUNTING_ALLOCATOR_H_
#define COMPASSD_TEST_COUNTING_ALLOCATOR_H_

#include <cstdint>

namespace compassd::testing {

// Global operator new calls (every form) in this process so far.
uint64_t HeapAllocationCount() noexcept;

}  // namespace compassd::testing

#endif  // COMPASSD_TEST_COUNTING_ALLOCATOR_H_
