#include "hcm/report/chart.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace hcm::report {
namespace {

std::string Number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}

// A "nice" tick step (1, 2 or 5 × 10^k) giving about `count` ticks over `range`.
double TickStep(double range, int count) {
  const double raw = range / count;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw) return m * mag;
  }
  return 10 * mag;
}

}  // namespace

Canvas DrawTimeline(const std::vector<Panel>& panels, double t_min, double t_max,
                    const ChartOptions& options) {
  if (panels.empty()) throw std::invalid_argument("DrawTimeline: no panels");
  if (!(t_max > t_min)) throw std::invalid_argument("DrawTimeline: empty time range");
  const int left = 110, right = 20, top = options.title.empty() ? 10 : 40, gap = 34, bottom = 56;
  const int height = top + static_cast<int>(panels.size()) * (options.panel_height + gap) + bottom;
  Canvas canvas(options.width, height);
  if (!options.title.empty()) canvas.Text(left, 10, options.title, colors::kBlack, 2);
  const int plot_w = options.width - left - right;
  auto tx = [&](double t) { return left + (t - t_min) / (t_max - t_min) * plot_w; };
  const double t_step = TickStep(t_max - t_min, 10);

  for (size_t p = 0; p < panels.size(); ++p) {
    const Panel& panel = panels[p];
    if (!(panel.y_max > panel.y_min))
      throw std::invalid_argument("DrawTimeline: panel '" + panel.title + "' y range");
    const int y0 = top + static_cast<int>(p) * (options.panel_height + gap) + 14;
    const int y1 = y0 + options.panel_height - 14;
    auto ty = [&](double y) { return y1 - (y - panel.y_min) / (panel.y_max - panel.y_min) * (y1 - y0); };
    canvas.Text(left, y0 - 16, panel.title, colors::kBlack);
    // Grid and axes.
    for (double t = std::ceil(t_min / t_step) * t_step; t <= t_max + 1e-9; t += t_step) {
      canvas.Line(tx(t), y0, tx(t), y1, colors::kLightGrey);
      if (p + 1 == panels.size()) canvas.Text(static_cast<int>(tx(t)) - 6, y1 + 6, Number(t), colors::kBlack);
    }
    std::vector<std::pair<double, std::string>> ticks = panel.y_ticks;
    if (ticks.empty()) {
      for (int i = 0; i <= 2; ++i) {
        const double v = panel.y_min + i * (panel.y_max - panel.y_min) / 2;
        ticks.emplace_back(v, Number(v));
      }
    }
    for (const auto& [v, label] : ticks) {
      canvas.Line(left, ty(v), left + plot_w, ty(v), colors::kLightGrey);
      canvas.Text(left - 8 - Canvas::TextWidth(label), static_cast<int>(ty(v)) - Canvas::TextHeight() / 2,
                  label, colors::kBlack);
    }
    canvas.Rect(left, y0, left + plot_w, y1, colors::kGrey);
    for (const ReferenceLine& r : panel.reference_lines) {
      canvas.Line(left, ty(r.value), left + plot_w, ty(r.value), r.color, 2, 6.0);
      if (!r.label.empty())
        canvas.Text(left + plot_w - Canvas::TextWidth(r.label) - 4,
                    static_cast<int>(ty(r.value)) - Canvas::TextHeight() - 1, r.label, r.color);
    }
    for (const TimeMarker& m : options.markers) {
      // A marker up to 1 s before the first sample (a command sent just before the samples start) is
      // drawn at the left edge.
      if (m.t < t_min - 1.0 || m.t > t_max) continue;
      const double x = tx(std::max(m.t, t_min));
      canvas.Line(x, y0, x, y1, m.color, 1, 3.0);
      if (p + 1 == panels.size() && !m.label.empty())
        canvas.Text(static_cast<int>(x) + 2, y1 + 6 + Canvas::TextHeight(), m.label, m.color);
    }
    // Series and legend.
    int legend_x = left + plot_w;
    for (auto it = panel.series.rbegin(); it != panel.series.rend(); ++it) {
      const Series& s = *it;
      if (s.t.size() != s.y.size())
        throw std::invalid_argument("DrawTimeline: series '" + s.label + "' sizes differ");
      for (size_t i = 1; i < s.t.size(); ++i) {
        if (s.step) {
          canvas.Line(tx(s.t[i - 1]), ty(s.y[i - 1]), tx(s.t[i]), ty(s.y[i - 1]), s.color, 2);
          canvas.Line(tx(s.t[i]), ty(s.y[i - 1]), tx(s.t[i]), ty(s.y[i]), s.color, 2);
        } else {
          canvas.Line(tx(s.t[i - 1]), ty(s.y[i - 1]), tx(s.t[i]), ty(s.y[i]), s.color, 2);
        }
      }
      legend_x -= Canvas::TextWidth(s.label) + 24;
      canvas.FillRect(legend_x, y0 - 12, legend_x + 10, y0 - 6, s.color);
      canvas.Text(legend_x + 14, y0 - 16, s.label, colors::kBlack);
    }
  }
  canvas.Text(left + plot_w / 2 - Canvas::TextWidth(options.time_label) / 2, height - 18, options.time_label,
              colors::kBlack);
  return canvas;
}

}  // namespace hcm::report
