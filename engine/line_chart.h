#pragma once
// Line charts as RGB images (engine/canvas.h): series of (x, y) points over a framed plot area with
// grid lines, tick labels from nice_ticks, a title, axis labels and a legend to the right. A
// non-finite x or y is a gap in its line. Deterministic to the byte.
#include <optional>
#include <string>
#include <vector>

#include "engine/colormap.h"
#include "engine/montage.h"
#include "engine/png.h"

namespace mondi {

struct Series {
  std::string name;
  std::vector<double> x, y;  // same length
  int thickness = 0;          // line width in pixels (0 = the chart's default)
};

struct ChartSpec {
  std::string title, x_label, y_label;
  int width = 720, height = 420;  // whole picture
  int text_scale = 1;
  std::optional<double> y_min, y_max;  // fixed y limits (default: the data's range plus 5%)
  bool integer_x = false;  // x values are counts (steps): no tick between two integers
  bool log_y = false;  // logarithmic y axis: values ≤ 0 are gaps; ticks at 1, 2, 5 × 10^k
};

struct ChartInfo {
  double x_lo = 0, x_hi = 0, y_lo = 0, y_hi = 0;  // axis limits
  std::vector<double> x_ticks, y_ticks;  // in data units (also with log_y)
  Rect plot;               // the plot area in pixels
  int drawn_series = 0;    // series with at least one finite point
};

// Tick values for a logarithmic axis over [lo, hi] (lo > 0): the powers of ten inside, or, when fewer
// than two fit, also their 2× and 5× multiples.
std::vector<double> log_ticks(double lo, double hi);

// The colour of series i (a fixed palette of 10, repeating).
Rgb8 series_color(int i);

Image8 draw_line_chart(const ChartSpec& spec, const std::vector<Series>& series, ChartInfo* info = nullptr);

}  // namespace mondi
