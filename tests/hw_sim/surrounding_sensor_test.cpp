// SurroundingSensor: intrusion flags against analytic capsule/box geometry, liveness, area validation,
// rate, fault injection (dropouts, stale, late) and determinism.
#include "hcm/hw_sim/surrounding_sensor.hpp"

#include <gtest/gtest.h>

namespace hcm::hw_sim {
namespace {

using interface::AreaCategory;
using interface::AreaSetting;
using interface::AreaSettingList;
using interface::SetResult;

AreaSetting Area(AreaCategory category, std::vector<double> a, std::vector<double> b) {
  AreaSetting s;
  s.category = category;
  s.area.start.position = std::move(a);
  s.area.end.position = std::move(b);
  return s;
}

Intruders PersonAt(double x, double y, double radius = 0.2) {
  Intruders in;
  in.capsules.push_back({{x, y, radius}, {x, y, 1.8 - radius}, radius});
  return in;
}

struct Recorded {
  std::vector<std::pair<double, interface::SurroundingRecognitionResult>> messages;
  interface::SurroundingCallback Callback() {
    return [this](const interface::SurroundingRecognitionResult& r, double stamp) {
      messages.emplace_back(stamp, r);
    };
  }
};

bool Intruded(const interface::SurroundingRecognitionResult& r, AreaCategory c) {
  for (const auto& i : r.intrusions)
    if (i.category == c) return i.intruded;
  ADD_FAILURE() << "category missing";
  return false;
}

TEST(SurroundingSensor, IntrusionMatchesCapsuleBoxGeometry) {
  SurroundingSensor sensor({}, interface::FrameRegistry::Default());
  AreaSettingList list;
  list.settings = {Area(AreaCategory::kDanger, {0.4, -0.2, 0.0}, {0.8, 0.2, 1.0}),
                   Area(AreaCategory::kWarning, {0.0, -1.0, 0.0}, {1.5, 1.0, 2.0})};
  const auto result = sensor.SetMonitoringAreas(list, {});
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(*result.value, SetResult::kSucceeded);
  // Torso radius 0.2: touches the danger box (x max 0.8) exactly when its axis is at x = 1.0.
  auto m = sensor.Measure(PersonAt(1.0, 0.0));
  ASSERT_EQ(m.intrusions.size(), 2u);
  EXPECT_EQ(m.intrusions[0].category, AreaCategory::kWarning);  // category order
  EXPECT_TRUE(Intruded(m, AreaCategory::kDanger));
  EXPECT_TRUE(Intruded(m, AreaCategory::kWarning));
  m = sensor.Measure(PersonAt(1.0 + 1e-9, 0.0));
  EXPECT_FALSE(Intruded(m, AreaCategory::kDanger));
  // Diagonal from the box corner (0.8, 0.2): distance sqrt(2)·0.14 = 0.198 < 0.2 → intruded; 0.15 → not.
  EXPECT_TRUE(Intruded(sensor.Measure(PersonAt(0.94, 0.34)), AreaCategory::kDanger));
  EXPECT_FALSE(Intruded(sensor.Measure(PersonAt(0.95, 0.35)), AreaCategory::kDanger));
  EXPECT_FALSE(Intruded(sensor.Measure(PersonAt(1.71, 0.0)), AreaCategory::kWarning));
  // An obstacle box counts too (detect_obstacles), unless disabled.
  Intruders box;
  box.obstacles.push_back(
      Solid::Box("crate", Eigen::Isometry3d(Eigen::Translation3d(0.6, 0, 0.5)), {0.1, 0.1, 0.1}));
  EXPECT_TRUE(Intruded(sensor.Measure(box), AreaCategory::kDanger));
  SurroundingSensorConfig people_only;
  people_only.detect_obstacles = false;
  SurroundingSensor blind(people_only, interface::FrameRegistry::Default());
  blind.SetMonitoringAreas(list, {});
  EXPECT_FALSE(Intruded(blind.Measure(box), AreaCategory::kDanger));
}

TEST(SurroundingSensor, AreasInAMillimetreFrameAreConverted) {
  interface::FrameRegistry frames = interface::FrameRegistry::Default();
  interface::FrameDefinition mm;
  mm.id = 1;
  mm.name = "world_mm";
  mm.parent = 0;
  mm.position = interface::PositionRepresentation::kCartesianMillimetres;
  frames.Add(mm);
  SurroundingSensor sensor({}, frames);
  AreaSettingList list;
  list.settings = {Area(AreaCategory::kDanger, {400, -200, 0}, {800, 200, 1000})};
  list.settings[0].area.start.frame_id = 1;
  list.settings[0].area.end.frame_id = 1;
  ASSERT_EQ(*sensor.SetMonitoringAreas(list, {}).value, SetResult::kSucceeded);
  EXPECT_TRUE(Intruded(sensor.Measure(PersonAt(0.99, 0.0)), AreaCategory::kDanger));
  EXPECT_FALSE(Intruded(sensor.Measure(PersonAt(1.01, 0.0)), AreaCategory::kDanger));
}

TEST(SurroundingSensor, InvalidOrTooManyAreasFailAndKeepThePreviousOnes) {
  SurroundingSensorConfig c;
  c.max_areas = 2;
  SurroundingSensor sensor(c, interface::FrameRegistry::Default());
  AreaSettingList good;
  good.settings = {Area(AreaCategory::kDanger, {0, 0, 0}, {1, 1, 1})};
  ASSERT_EQ(*sensor.SetMonitoringAreas(good, {}).value, SetResult::kSucceeded);

  AreaSettingList degenerate;
  degenerate.settings = {Area(AreaCategory::kCaution, {0, 0, 0}, {1, 1, 1}),
                         Area(AreaCategory::kSafe, {0, 0, 0}, {1, 0, 1})};
  auto r = sensor.SetMonitoringAreas(degenerate, {});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r.value, SetResult::kFailed);
  EXPECT_EQ(sensor.last_error(), "settings[1]: degenerate box (zero extent on an axis)");
  ASSERT_EQ(sensor.areas().size(), 1u);
  EXPECT_EQ(sensor.areas()[0].category, AreaCategory::kDanger);

  AreaSettingList too_many;
  too_many.settings.assign(3, Area(AreaCategory::kSafe, {0, 0, 0}, {1, 1, 1}));
  EXPECT_EQ(*sensor.SetMonitoringAreas(too_many, {}).value, SetResult::kFailed);
  EXPECT_EQ(sensor.last_error(), "3 areas, the sensor supports at most 2");

  AreaSettingList short_corner;
  short_corner.settings = {Area(AreaCategory::kSafe, {0, 0}, {1, 1, 1})};
  EXPECT_EQ(*sensor.SetMonitoringAreas(short_corner, {}).value, SetResult::kFailed);
  AreaSettingList unknown_frame = good;
  unknown_frame.settings[0].area.start.frame_id = 77;
  unknown_frame.settings[0].area.end.frame_id = 77;
  EXPECT_EQ(*sensor.SetMonitoringAreas(unknown_frame, {}).value, SetResult::kFailed);
  EXPECT_EQ(sensor.last_error(), "settings[0]: unknown FrameId 77");

  interface::CallOptions cancelled;
  cancelled.cancel.Cancel();
  EXPECT_EQ(sensor.SetMonitoringAreas(good, cancelled).status.code, interface::CallStatus::Code::kCancelled);
  SurroundingSensorConfig zero_rate;
  zero_rate.rate_hz = 0.0;
  EXPECT_THROW(SurroundingSensor(zero_rate, interface::FrameRegistry::Default()), std::invalid_argument);
}

TEST(SurroundingSensor, PublishesAtItsRateAndNeverAnEmptyMessage) {
  SurroundingSensor sensor({}, interface::FrameRegistry::Default());
  Recorded rec;
  interface::Subscription sub = sensor.Subscribe(rec.Callback());
  for (int k = 0; k <= 1000; ++k) sensor.Tick(k * 1e-3, {});
  ASSERT_EQ(rec.messages.size(), 31u);  // t = 0, 1/30, ..., 1
  for (std::size_t i = 0; i < rec.messages.size(); ++i) {
    EXPECT_NEAR(rec.messages[i].first, i / 30.0, 1e-12);
    ASSERT_EQ(rec.messages[i].second.intrusions.size(), 1u);  // no areas: one {safe, false}
    EXPECT_EQ(rec.messages[i].second.intrusions[0].category, AreaCategory::kSafe);
  }
  SurroundingSensorConfig all;
  all.report_all_categories = true;
  SurroundingSensor every(all, interface::FrameRegistry::Default());
  EXPECT_EQ(every.Measure({}).intrusions.size(), 4u);
  sub.Reset();
  sensor.Tick(2.0, {});
  EXPECT_EQ(rec.messages.size(), 31u);
}

TEST(SurroundingSensor, DropoutWindowLatencyStaleAndLate) {
  SurroundingSensorConfig c;
  c.rate_hz = 100;
  c.dropout_windows = {{0.2, 0.4}};
  c.latency_s = 0.005;
  SurroundingSensor sensor(c, interface::FrameRegistry::Default());
  std::vector<std::pair<double, double>> got;  // (delivery time, stamp)
  double now = 0;
  auto sub = sensor.Subscribe([&](const auto&, double stamp) { got.emplace_back(now, stamp); });
  for (int k = 0; k <= 1000; ++k) {
    now = k * 1e-3;
    sensor.Tick(now, {});
  }
  EXPECT_EQ(sensor.counters().dropped, 20u);
  for (const auto& [t, stamp] : got) {
    EXPECT_FALSE(stamp >= 0.2 - 1e-9 && stamp < 0.4 - 1e-9) << stamp;
    EXPECT_NEAR(t - stamp, 0.005, 1e-9);
  }

  SurroundingSensorConfig s;
  s.stale_probability = 1.0;
  SurroundingSensor stale(s, interface::FrameRegistry::Default());
  std::vector<double> stamps;
  auto sub2 = stale.Subscribe([&](const auto&, double stamp) { stamps.push_back(stamp); });
  for (int k = 0; k <= 200; ++k) stale.Tick(k * 1e-3, {});
  ASSERT_GE(stamps.size(), 3u);
  for (double st : stamps) EXPECT_EQ(st, 0.0);  // every message after the first repeats it

  SurroundingSensorConfig l;
  l.late_probability = 0.5;
  l.late_delay_s = 0.1;
  l.seed = 5;
  auto run = [&](SurroundingSensorConfig config) {
    SurroundingSensor late(config, interface::FrameRegistry::Default());
    std::vector<std::pair<double, double>> out;
    double t_now = 0;
    auto sub3 = late.Subscribe([&](const auto&, double stamp) { out.emplace_back(t_now, stamp); });
    for (int k = 0; k <= 1000; ++k) {
      t_now = k * 1e-3;
      late.Tick(t_now, {});
    }
    return out;
  };
  const auto a = run(l);
  bool out_of_order = false;
  int late_count = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].first - a[i].second > 0.05) ++late_count;
    if (i > 0 && a[i].second < a[i - 1].second) out_of_order = true;
  }
  EXPECT_GT(late_count, 3);
  EXPECT_TRUE(out_of_order);
  EXPECT_EQ(run(l), a);  // deterministic from the seed
}

}  // namespace
}  // namespace hcm::hw_sim
