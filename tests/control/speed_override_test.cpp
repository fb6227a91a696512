// Override shaper (C¹, bounded k̇ and k̈, transition times) and area arbiter (hysteresis, liveness).
#include "hcm/control/speed_override.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace hcm::control {
namespace {

constexpr double kDt = 1e-3;

struct Trace {
  std::vector<double> k, kdot, dtau;
};

// Runs the shaper through a target schedule (target per tick).
Trace RunShaper(OverrideShaper& shaper, const std::vector<double>& targets, const ShaperLimits& limits) {
  Trace t;
  for (double target : targets) {
    t.dtau.push_back(shaper.Step(target, kDt, limits).dtau);
    t.k.push_back(shaper.k());
    t.kdot.push_back(shaper.kdot());
  }
  return t;
}

std::vector<double> Schedule(std::initializer_list<std::pair<double, double>> pieces) {
  std::vector<double> out;
  for (const auto& [value, seconds] : pieces) {
    const int n = static_cast<int>(std::lround(seconds / kDt));
    out.insert(out.end(), n, value);
  }
  return out;
}

TEST(OverrideShaper, StepArrivesInTransitionTimeWithoutOvershoot) {
  const ShaperLimits limits;  // 4 /s, 20 /s²
  for (const auto& [k0, k1] : std::vector<std::pair<double, double>>{
           {0.0, 1.0}, {1.0, 0.5}, {1.0, 0.25}, {1.0, 0.0}, {0.25, 0.0}, {0.0, 0.1}}) {
    OverrideShaper shaper(k0);
    const double T = TransitionTime(k0, k1, limits);
    const Trace t = RunShaper(shaper, Schedule({{k1, T + 0.2}}), limits);
    const int n_arrive = static_cast<int>(std::ceil(T / kDt - 1e-9));
    SCOPED_TRACE("k0 " + std::to_string(k0) + " -> k1 " + std::to_string(k1));
    EXPECT_NEAR(t.k[n_arrive - 1], k1, 1e-12);          // arrived exactly at the end of the transition time
    EXPECT_GT(std::abs(t.k[n_arrive - 3] - k1), 1e-9);  // and not much earlier (time-optimal)
    for (double k : t.k) {
      EXPECT_GE(k, std::min(k0, k1) - 1e-12);
      EXPECT_LE(k, std::max(k0, k1) + 1e-12);
    }
  }
}

TEST(OverrideShaper, DocumentedTransitionTimes) {
  const ShaperLimits limits;
  EXPECT_NEAR(TransitionTime(1.0, 0.0, limits), 0.45, 1e-12);
  EXPECT_NEAR(TransitionTime(1.0, 0.5, limits), 0.316227766, 1e-9);
  EXPECT_NEAR(TransitionTime(1.0, 0.25, limits), 0.387298335, 1e-9);
  EXPECT_NEAR(TransitionTime(0.25, 0.0, limits), 0.223606798, 1e-9);
}

TEST(OverrideShaper, C1WithBoundedDerivativesUnderRandomTargets) {
  const ShaperLimits limits{3.0, 15.0};
  OverrideShaper shaper(0.0);
  // A nasty schedule: steps, reversals mid-transition, repeated flips every few ms.
  std::vector<double> targets =
      Schedule({{1.0, 0.1}, {0.0, 0.05}, {0.7, 0.2}, {0.2, 0.03}, {0.9, 0.4}, {0.0, 0.5}, {0.5, 0.5}});
  for (int i = 0; i < 300; ++i) targets.push_back((i / 7) % 2 ? 0.8 : 0.3);
  const Trace t = RunShaper(shaper, targets, limits);
  double prev_k = 0.0, prev_v = 0.0;
  for (size_t i = 0; i < t.k.size(); ++i) {
    // C¹: k̇ continuous (changes by at most kddot_max per tick), |k̇| bounded.
    EXPECT_LE(std::abs(t.kdot[i]), limits.kdot_max + 1e-12) << i;
    EXPECT_LE(std::abs(t.kdot[i] - prev_v), limits.kddot_max * kDt + 1e-12) << i;
    // k consistent with k̇ (mean-value bound).
    EXPECT_LE(std::abs(t.k[i] - prev_k), limits.kdot_max * kDt + 1e-12) << i;
    EXPECT_GE(t.k[i], -1e-12);
    EXPECT_LE(t.k[i], 1.0 + 1e-12);
    prev_k = t.k[i];
    prev_v = t.kdot[i];
  }
}

TEST(OverrideShaper, VirtualTimeIncrementIsTheExactIntegralOfK) {
  const ShaperLimits limits;
  OverrideShaper shaper(0.0);
  OverrideShaper::Prediction p = shaper.Predict(1.0, limits);
  const Trace t = RunShaper(shaper, Schedule({{1.0, 1.0}}), limits);
  // Reaching 1 from rest at 0 in T = 0.45 s: ∫k dt over the transition is T/2 by symmetry of the profile.
  EXPECT_NEAR(p.duration, 0.45, 1e-12);
  EXPECT_NEAR(p.dtau, 0.225, 1e-12);
  double sum = 0.0;
  for (double d : t.dtau) sum += d;
  EXPECT_NEAR(sum, 0.225 + (1.0 - 0.45), 1e-9);
}

TEST(OverrideShaper, PredictionMatchesSimulatedStopFromAMovingState) {
  const ShaperLimits limits;
  OverrideShaper shaper(0.0);
  RunShaper(shaper, Schedule({{1.0, 0.13}}), limits);  // mid-transition, accelerating
  const OverrideShaper::Prediction p = shaper.Predict(0.0, limits);
  const Trace t = RunShaper(shaper, Schedule({{0.0, 1.0}}), limits);
  int n_stop = 0;
  while (t.k[n_stop] > 0.0) ++n_stop;
  double tau = 0.0;
  for (double d : t.dtau) tau += d;
  EXPECT_NEAR((n_stop + 1) * kDt, p.duration, kDt);
  EXPECT_NEAR(tau, p.dtau, 1e-9);
}

TEST(ShaperLimits, InvalidLimitsAreExplained) {
  std::string why;
  EXPECT_FALSE((ShaperLimits{0.0, 1.0}).IsValid(&why));
  EXPECT_NE(why.find("kdot_max must be a positive finite number"), std::string::npos) << why;
  EXPECT_FALSE((ShaperLimits{1.0, -2.0}).IsValid(&why));
  EXPECT_NE(why.find("kddot_max"), std::string::npos) << why;
  EXPECT_TRUE(ShaperLimits{}.IsValid(&why));
}

TEST(OverrideMap, DefaultsAndValidation) {
  OverrideMap map;
  EXPECT_EQ(map[AreaCategory::kSafe].k, 1.0);
  EXPECT_EQ(map[AreaCategory::kCaution].k, 0.5);
  EXPECT_EQ(map[AreaCategory::kWarning].k, 0.25);
  EXPECT_EQ(map[AreaCategory::kWarning].tcp_speed_cap, 0.25);
  EXPECT_EQ(map[AreaCategory::kDanger].k, 0.0);
  std::string why;
  EXPECT_TRUE(map.IsValid(&why)) << why;

  OverrideMap bad = map;
  bad[AreaCategory::kWarning].k = 0.6;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("override.warning allows more speed than the lower-risk category caution"),
            std::string::npos)
      << why;
  bad = map;
  bad[AreaCategory::kDanger].k = 0.1;
  bad[AreaCategory::kDanger].tcp_speed_cap = 0.1;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("danger.k must be 0"), std::string::npos) << why;
  bad = map;
  bad[AreaCategory::kSafe].k = 1.5;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("override.safe.k must be in [0, 1], got 1.5"), std::string::npos) << why;
}

TEST(AreaArbiter, DangerBeforeTheFirstReportAndResumeAfterHold) {
  AreaArbiter arb(ArbiterConfig{1.0, 0.1});
  EXPECT_EQ(arb.Update(0.0), AreaCategory::kDanger);
  EXPECT_TRUE(arb.silent());
  // The first report arrives at 0.05 s: silence counted as danger until then, so danger holds 1 s more.
  for (int i = 50; i < 1050; i += 10) {
    arb.OnReport(AreaCategory::kSafe, i * 1e-3);
    EXPECT_EQ(arb.Update(i * 1e-3), AreaCategory::kDanger) << i;
    EXPECT_EQ(arb.Update(i * 1e-3 + 0.009), AreaCategory::kDanger) << i;
  }
  for (int i = 1050; i < 1200; i += 10) {
    arb.OnReport(AreaCategory::kSafe, i * 1e-3);
    EXPECT_FALSE(arb.silent());
    EXPECT_EQ(arb.Update(i * 1e-3 + 0.001), AreaCategory::kSafe) << i;
  }
}

TEST(AreaArbiter, EscalatesAtOnceAndResumesStepwiseAfterTheHoldTime) {
  AreaArbiter arb(ArbiterConfig{0.5, 0.1});
  const double dt = 0.001;
  // Report every 10 ms: safe until 1 s (to clear the start-up danger), warning at 2.0 s for 0.2 s, then
  // caution for 0.3 s, then safe.
  std::vector<std::pair<double, AreaCategory>> changes;  // time the effective category changed
  AreaCategory last = arb.Update(0.0);
  for (int i = 0; i <= 4000; ++i) {
    const double t = i * dt;
    if (i % 10 == 0) {
      AreaCategory c = AreaCategory::kSafe;
      if (t >= 2.0 && t < 2.2) c = AreaCategory::kWarning;
      if (t >= 2.2 - 1e-9 && t < 2.5) c = AreaCategory::kCaution;
      arb.OnReport(c, t);
    }
    const AreaCategory e = arb.Update(t);
    if (e != last) changes.emplace_back(t, e);
    last = e;
  }
  ASSERT_EQ(changes.size(), 4u);
  EXPECT_EQ(changes[0].second, AreaCategory::kSafe);  // start-up danger cleared 0.5 s after the first report
  EXPECT_NEAR(changes[0].first, 0.5, 1.5e-3);
  EXPECT_EQ(changes[1].second, AreaCategory::kWarning);  // immediate
  EXPECT_NEAR(changes[1].first, 2.0, 1e-9);
  // The last warning report was at 2.19 s: caution from 2.69 s; the last caution report at 2.49 s: safe
  // at 2.99 s.
  EXPECT_EQ(changes[2].second, AreaCategory::kCaution);
  EXPECT_NEAR(changes[2].first, 2.69, 1.5e-3);
  EXPECT_EQ(changes[3].second, AreaCategory::kSafe);
  EXPECT_NEAR(changes[3].first, 2.99, 1.5e-3);
}

TEST(AreaArbiter, SilenceLongerThanTheTimeoutIsDanger) {
  AreaArbiter arb(ArbiterConfig{0.2, 0.1});
  for (int i = 0; i <= 100; ++i) arb.OnReport(AreaCategory::kSafe, i * 0.01);  // reports until t = 1.0 s
  EXPECT_EQ(arb.Update(1.0), AreaCategory::kSafe);
  EXPECT_EQ(arb.Update(1.099), AreaCategory::kSafe);  // within the timeout: not silent
  EXPECT_FALSE(arb.silent());
  EXPECT_EQ(arb.Update(1.1005), AreaCategory::kDanger);
  EXPECT_TRUE(arb.silent());
  // Reports resume at 1.3 s: the silence until then counts as danger for the hold time (until 1.5 s), even
  // though Update() was not called during the silence.
  for (int i = 0; i <= 4; ++i) {
    arb.OnReport(AreaCategory::kSafe, 1.3 + 0.05 * i);
    EXPECT_EQ(arb.Update(1.3 + 0.05 * i), AreaCategory::kDanger) << i;
    EXPECT_FALSE(arb.silent());
  }
  EXPECT_EQ(arb.Update(1.51), AreaCategory::kSafe);
}

TEST(ArbiterConfig, Validation) {
  std::string why;
  EXPECT_FALSE((ArbiterConfig{-1.0, 0.1}).IsValid(&why));
  EXPECT_NE(why.find("resume_hold_time must be >= 0 s"), std::string::npos) << why;
  EXPECT_FALSE((ArbiterConfig{1.0, 0.0}).IsValid(&why));
  EXPECT_NE(why.find("liveness_timeout must be > 0 s"), std::string::npos) << why;
}

}  // namespace
}  // namespace hcm::control
