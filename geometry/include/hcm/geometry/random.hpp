// A small, fast, portable pseudo-random generator (xoshiro256++ seeded through splitmix64) with uniform and
// Gaussian draws. Unlike std::normal_distribution its output is identical on every standard library, so
// seeded simulations and samplings reproduce bit-for-bit across platforms (up to libm's log/exp in the
// Gaussian's rare slow path).
#pragma once

#include <cmath>
#include <cstdint>

namespace hcm::geometry {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) { Seed(seed); }

  void Seed(std::uint64_t seed) {
    for (auto& word : s_) {
      seed += 0x9E3779B97F4A7C15ull;  // splitmix64
      std::uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      word = z ^ (z >> 31);
    }
  }

  /// 64 uniformly random bits.
  std::uint64_t NextU64() {
    const std::uint64_t result = Rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }

  /// Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }

  /// Uniform in (0, 1): never 0, safe for log().
  double UniformOpen() { return (static_cast<double>(NextU64() >> 11) + 0.5) * 0x1.0p-53; }

  /// Standard normal N(0, 1) by the ziggurat method (Marsaglia & Tsang 2000, 128 layers; the layer index
  /// and the 32-bit abscissa come from disjoint bits of one 64-bit draw). About 99 % of draws cost one
  /// generator step, a multiply and a compare.
  double Gaussian() {
    const std::uint64_t bits = NextU64();
    const int layer = static_cast<int>(bits & 127u);
    const auto hz = static_cast<std::int32_t>(static_cast<std::uint32_t>(bits >> 32));
    const std::int64_t mag = hz < 0 ? -static_cast<std::int64_t>(hz) : hz;
    if (mag < kZiggurat.k[layer]) return hz * kZiggurat.w[layer];
    return GaussianSlow(hz, layer);
  }

 private:
  struct ZigguratTables {
    std::int64_t k[128];
    double w[128];
    double f[128];
  };
  // Built during static initialisation of libhcm_geometry: do not draw Gaussians from other static
  // initialisers.
  static const ZigguratTables kZiggurat;
  double GaussianSlow(std::int32_t hz, int layer);

  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4] = {};
};

}  // namespace hcm::geometry
