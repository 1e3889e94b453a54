// Bounded sizes of the heaviest unit tests for the emulated ARM runs.
//
// .ci/cross-test runs the whole unit suite of the arm64 and armhf builds
// under QEMU's user-mode emulation, where a compute-bound test runs several
// times slower than natively (compare the per-test times of its ctest runs
// with the native build's). Unless given --full it sets
// COMPASSD_TEST_BOUNDED=1: the heaviest tests under emulation then run a
// documented subset of their cases (each such test says which), so that
// every test still runs on both targets within CI's budget. The native runs
// and `.ci/cross-test --full` (COMPASSD_CI_ARM=full .ci/test, for release
// checks) leave it unset and run every test at its full size.
#ifndef COMPASSD_TEST_TEST_BOUNDS_H_
#define COMPASSD_TEST_TEST_BOUNDS_H_

#include <cstdlib>
#include <string_view>

namespace compassd::test {

// True when COMPASSD_TEST_BOUNDED is set to anything but "" or "0".
inline bool BoundedRun() {
  const char* text = std::getenv("COMPASSD_TEST_BOUNDED");
  return text != nullptr && *text != '\0' && std::string_view(text) != "0";
}

// `full` in a full run, `bounded` in a bounded one.
template <typename T>
T FullOrBounded(T full, T bounded) {
  return BoundedRun() ? bounded : full;
}

}  // namespace compassd::test

#endif  // COMPASSD_TEST_TEST_BOUNDS_H_
