#include "hcm/report/chart.hpp"

#include <gtest/gtest.h>

namespace hcm::report {
namespace {

int CountColour(const Canvas& canvas, Rgb color) {
  int n = 0;
  for (int y = 0; y < canvas.height(); ++y) {
    for (int x = 0; x < canvas.width(); ++x) n += canvas.at(x, y) == color;
  }
  return n;
}

TEST(Chart, DrawsEverySeriesInItsPanel) {
  Panel speed{"TCP speed (m/s)", 0.0, 1.0, {}, {}, {{0.25, colors::kRed, "cap 0.25 m/s"}}};
  speed.series.push_back({"tcp", {0, 1, 2}, {0.0, 0.8, 0.1}, colors::kBlue, false});
  Panel category{"area", 0, 3, {}, {{0, "safe"}, {3, "danger"}}, {}};
  category.series.push_back({"category", {0, 1, 2}, {0, 3, 0}, colors::kOrange, true});
  const Canvas canvas = DrawTimeline({speed, category}, 0.0, 2.0,
                                     {800, 120, "demo", "time (s)", {{1.0, "#2", colors::kPurple}}});
  EXPECT_EQ(canvas.width(), 800);
  EXPECT_GT(CountColour(canvas, colors::kBlue), 100);
  EXPECT_GT(CountColour(canvas, colors::kOrange), 100);
  EXPECT_GT(CountColour(canvas, colors::kRed), 50);     // the dashed reference line (and its label)
  EXPECT_GT(CountColour(canvas, colors::kPurple), 30);  // the marker at t = 1 s across both panels
}

TEST(Chart, RejectsBadInput) {
  Panel p{"p", 0, 1, {}, {}, {}};
  EXPECT_THROW(DrawTimeline({}, 0, 1, {}), std::invalid_argument);
  EXPECT_THROW(DrawTimeline({p}, 1, 1, {}), std::invalid_argument);
  p.series.push_back({"s", {0, 1}, {0}, colors::kBlue, false});
  try {
    DrawTimeline({p}, 0, 1, {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "DrawTimeline: series 's' sizes differ");
  }
}

}  // namespace
}  // namespace hcm::report
