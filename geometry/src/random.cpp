#include "hcm/geometry/random.hpp"

#include <cmath>
#include <cstdlib>

namespace hcm::geometry {

// Marsaglia & Tsang, "The ziggurat method for generating random variables", J. Stat. Software 5(8), 2000:
// 128 layers of equal area v under the normal density's right half, the base layer's tail beyond r.
const Rng::ZigguratTables Rng::kZiggurat = [] {
  ZigguratTables t{};
  const double m1 = 2147483648.0;  // 2^31
  const double vn = 9.91256303526217e-3;
  double dn = 3.442619855899, tn = dn;
  const double q = vn / std::exp(-0.5 * dn * dn);
  t.k[0] = static_cast<std::int64_t>((dn / q) * m1);
  t.k[1] = 0;
  t.w[0] = q / m1;
  t.w[127] = dn / m1;
  t.f[0] = 1.0;
  t.f[127] = std::exp(-0.5 * dn * dn);
  for (int i = 126; i >= 1; --i) {
    dn = std::sqrt(-2.0 * std::log(vn / dn + std::exp(-0.5 * dn * dn)));
    t.k[i + 1] = static_cast<std::int64_t>((dn / tn) * m1);
    tn = dn;
    t.f[i] = std::exp(-0.5 * dn * dn);
    t.w[i] = dn / m1;
  }
  return t;
}();

double Rng::GaussianSlow(std::int32_t hz, int layer) {
  constexpr double r = 3.442619855899;
  const ZigguratTables& t = kZiggurat;
  for (;;) {
    const double x = hz * t.w[layer];
    if (layer == 0) {  // the tail beyond r (Marsaglia's exponential rejection)
      double xt, y;
      do {
        xt = -std::log(UniformOpen()) / r;
        y = -std::log(UniformOpen());
      } while (y + y < xt * xt);
      return hz > 0 ? r + xt : -r - xt;
    }
    if (t.f[layer] + UniformOpen() * (t.f[layer - 1] - t.f[layer]) < std::exp(-0.5 * x * x)) return x;
    const std::uint64_t bits = NextU64();
    layer = static_cast<int>(bits & 127u);
    hz = static_cast<std::int32_t>(static_cast<std::uint32_t>(bits >> 32));
    const std::int64_t mag = hz < 0 ? -static_cast<std::int64_t>(hz) : hz;
    if (mag < t.k[layer]) return hz * t.w[layer];
  }
}

}  // namespace hcm::geometry
