// compassd — the simulator's random numbers: xoshiro256** seeded through
// splitmix64, Gaussian by the polar Box–Muller method. Written out here
// (rather than std::normal_distribution, whose output is
// implementation-defined) so that a seed gives the same stream with every
// compiler and standard library. noexcept, no allocation.
#ifndef COMPASSD_SIM_SIM_RANDOM_H_
#define COMPASSD_SIM_SIM_RANDOM_H_

#include <cmath>
#include <cstdint>

namespace compassd {

class SimRandom {
 public:
  explicit SimRandom(uint64_t seed = 1) noexcept { Seed(seed); }

  void Seed(uint64_t seed) noexcept {
    uint64_t x = seed;
    for (uint64_t& word : state_) word = SplitMix64(&x);
    have_spare_ = false;
  }

  uint64_t NextU64() noexcept {
    const uint64_t result = Rotl(state_[1] * 5, 7) * 9;
    const uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = Rotl(state_[3], 45);
    return result;
  }

  // Uniform in [0, 1).
  double Uniform() noexcept { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) noexcept { return lo + (hi - lo) * Uniform(); }
  // Standard normal.
  double Normal() noexcept {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * Uniform() - 1.0;
      v = 2.0 * Uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double factor = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * factor;
    have_spare_ = true;
    return u * factor;
  }

 private:
  static uint64_t Rotl(uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
  static uint64_t SplitMix64(uint64_t* x) noexcept {
    uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }

  uint64_t state_[4] = {0, 0, 0, 0};
  bool have_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace compassd

#endif  // COMPASSD_SIM_SIM_RANDOM_H_
