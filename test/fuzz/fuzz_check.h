// compassd — the one helper the libFuzzer harnesses share: an invariant
// check that crashes (so libFuzzer records the input as a crash, saves it
// as crash-<sha1> and CI fails) with a message saying which rule broke.
#ifndef COMPASSD_TEST_FUZZ_FUZZ_CHECK_H_
#define COMPASSD_TEST_FUZZ_FUZZ_CHECK_H_

#include <cstdio>
#include <cstdlib>

#define FUZZ_CHECK(condition, message)                                              \
  do {                                                                              \
    if (!(condition)) {                                                             \
      std::fprintf(stderr, "%s:%d: invariant broken: %s (%s)\n", __FILE__, __LINE__, \
                   #condition, message);                                            \
      std::abort();                                                                 \
    }                                                                               \
  } while (0)

#endif  // COMPASSD_TEST_FUZZ_FUZZ_CHECK_H_
