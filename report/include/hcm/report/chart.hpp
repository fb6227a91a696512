// Time-series charts for reports: stacked panels sharing one time axis (e.g. the demo's timeline of area
// category, speed override and TCP speed).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "hcm/report/canvas.hpp"

namespace hcm::report {

struct Series {
  std::string label;
  std::vector<double> t;  // s, increasing
  std::vector<double> y;  // same size as t
  Rgb color = colors::kBlue;
  bool step = false;  // draw as a step function (value holds until the next sample)
};

// A horizontal reference line (e.g. a speed limit), drawn dashed with its label at the right end.
struct ReferenceLine {
  double value = 0.0;
  Rgb color = colors::kRed;
  std::string label;
};

// A moment marked across every panel (e.g. a command's start), drawn as a thin vertical line with its label
// under the time axis (at the left edge when it is up to 1 s before t_min).
struct TimeMarker {
  double t = 0.0;
  std::string label;
  Rgb color = colors::kGrey;
};

struct Panel {
  std::string title;
  double y_min = 0.0, y_max = 1.0;
  std::vector<Series> series;
  // Labelled ticks on the y axis; empty = 3 numeric ticks.
  std::vector<std::pair<double, std::string>> y_ticks;
  std::vector<ReferenceLine> reference_lines;
};

struct ChartOptions {
  int width = 1200;
  int panel_height = 160;
  std::string title;
  std::string time_label = "time (s)";
  std::vector<TimeMarker> markers;
};

// Draws the panels over [t_min, t_max] into a new canvas. Throws std::invalid_argument for an empty panel
// list, t_max <= t_min, a panel with y_max <= y_min, or a series whose t and y sizes differ.
Canvas DrawTimeline(const std::vector<Panel>& panels, double t_min, double t_max,
                    const ChartOptions& options);

}  // namespace hcm::report
