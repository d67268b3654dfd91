#include "engine/line_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "engine/bitmap_font.h"
#include "engine/canvas.h"

namespace mondi {

Rgb8 series_color(int i) {
  static constexpr Rgb8 kPalette[] = {{0, 90, 200},   {220, 60, 30},  {30, 150, 60},  {150, 60, 170},
                                      {230, 150, 0},  {0, 160, 170},  {120, 80, 40},  {220, 80, 150},
                                      {90, 90, 90},   {150, 170, 0}};
  constexpr int n = int(sizeof kPalette / sizeof kPalette[0]);
  return kPalette[((i % n) + n) % n];
}

namespace {

bool finite_point(const Series& s, std::size_t i) { return std::isfinite(s.x[i]) && std::isfinite(s.y[i]); }

Image8 draw_chart(const ChartSpec& spec, const std::vector<Series>& series, ChartInfo* info, bool log_axis);

// [lo, hi] made non-empty: a single value v becomes v ± max(|v|·5%, 0.5) (so a lone step or a flat
// loss still has an axis).
void widen(double& lo, double& hi) {
  if (hi > lo) return;
  const double d = std::max(std::abs(lo) * 0.05, 0.5);
  lo -= d, hi += d;
}

// A label for a tick on a logarithmic axis ("0.01", "200", "1e-05").
std::string log_label(double v) {
  const double e = std::floor(std::log10(v) + 1e-9);
  if (e >= 5 || e <= -4) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.0e", v);
    return buf;
  }
  return format_tick(v, std::pow(10.0, e));
}

}  // namespace

std::vector<double> log_ticks(double lo, double hi) {
  std::vector<double> out;
  if (!(lo > 0) || !(hi > lo) || !std::isfinite(hi)) return out;
  const int a = int(std::floor(std::log10(lo))), b = int(std::ceil(std::log10(hi)));
  for (const std::vector<double>& ms : {std::vector<double>{1.0}, std::vector<double>{1.0, 2.0, 5.0}}) {
    out.clear();
    for (int e = a; e <= b; ++e)
      for (double m : ms) {
        const double v = m * std::pow(10.0, e);
        if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) out.push_back(v);
      }
    if (out.size() >= 2) break;
  }
  return out;
}

Image8 draw_line_chart(const ChartSpec& spec, const std::vector<Series>& series, ChartInfo* info) {
  for (const Series& s : series)
    if (s.x.size() != s.y.size())
      throw std::invalid_argument("draw_line_chart: series '" + s.name + "' has " + std::to_string(s.x.size()) +
                                  " x values and " + std::to_string(s.y.size()) + " y values");
  if (spec.log_y) {
    std::vector<Series> logged = series;
    for (Series& s : logged)
      for (double& y : s.y) y = y > 0 ? std::log10(y) : NAN;
    ChartSpec linear = spec;
    linear.log_y = false;
    if (linear.y_min) linear.y_min = *linear.y_min > 0 ? std::log10(*linear.y_min) : NAN;
    if (linear.y_max) linear.y_max = *linear.y_max > 0 ? std::log10(*linear.y_max) : NAN;
    return draw_chart(linear, logged, info, true);
  }
  return draw_chart(spec, series, info, false);
}

namespace {

// The chart on a linear y axis; log_axis = the y values are log10 of the data (ticks and limits too).
Image8 draw_chart(const ChartSpec& spec, const std::vector<Series>& series, ChartInfo* info, bool log_axis) {
  const int sc = std::max(spec.text_scale, 1), th = font::text_height(sc), pad = 6 * sc;
  ChartInfo ci;
  double xl = INFINITY, xh = -INFINITY, yl = INFINITY, yh = -INFINITY;
  for (const Series& s : series) {
    bool any = false;
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (finite_point(s, i)) {
        any = true;
        xl = std::min(xl, s.x[i]), xh = std::max(xh, s.x[i]);
        yl = std::min(yl, s.y[i]), yh = std::max(yh, s.y[i]);
      }
    ci.drawn_series += any;
  }
  const bool empty = ci.drawn_series == 0;
  if (empty) xl = 0, xh = 1, yl = 0, yh = 1;
  widen(xl, xh);
  if (!empty && yh > yl) {
    const double m = 0.05 * (yh - yl);
    yl -= m, yh += m;
  }
  widen(yl, yh);
  if (spec.y_min && std::isfinite(*spec.y_min)) yl = *spec.y_min;
  if (spec.y_max && std::isfinite(*spec.y_max)) yh = *spec.y_max;
  if (!(yh > yl)) widen(yl, yh);

  // Legend width, left margin for the y tick labels.
  int legend_w = 0;
  for (const Series& s : series) legend_w = std::max(legend_w, 4 * th + font::text_width(s.name, sc));
  if (legend_w > 0) legend_w += 2 * pad;
  const int plot_h_guess = spec.height - (3 * th + 4 * pad) - (2 * th + 3 * pad);
  // y ticks as (position on the axis, label, value in data units).
  std::vector<double> yt, ypos;
  std::vector<std::string> ylabels;
  if (log_axis) {
    for (double v : log_ticks(std::pow(10.0, yl), std::pow(10.0, yh)))
      yt.push_back(v), ypos.push_back(std::log10(v)), ylabels.push_back(log_label(v));
  } else {
    const int n = std::max(2, plot_h_guess / (3 * th));
    const double ystep = nice_step(yl, yh, n);
    for (double v : nice_ticks(yl, yh, n)) yt.push_back(v), ypos.push_back(v), ylabels.push_back(format_tick(v, ystep));
  }
  int ylab_w = 0;
  for (const std::string& l : ylabels) ylab_w = std::max(ylab_w, font::text_width(l, sc));
  Rect plot;
  plot.x = pad + ylab_w + 3 * sc;
  plot.y = pad + 2 * (th + pad);  // title, y label
  plot.w = spec.width - plot.x - legend_w - pad;
  plot.h = spec.height - plot.y - (2 * th + 3 * pad);
  if (plot.w < 40 || plot.h < 40)
    throw std::invalid_argument("draw_line_chart: " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                                " is too small for the plot, its labels and legend");
  const int xn = std::max(2, plot.w / (font::text_width("00000", sc) + 4 * th));
  std::vector<double> xt = nice_ticks(xl, xh, xn);
  double xstep = nice_step(xl, xh, xn);
  if (spec.integer_x && xstep < 1) {
    xstep = 1, xt.clear();
    for (double v = std::ceil(xl); v <= xh; ++v) xt.push_back(v);
  }

  Canvas c(spec.width, spec.height);
  auto px = [&](double x) { return plot.x + int(std::lround((x - xl) / (xh - xl) * (plot.w - 1))); };
  auto py = [&](double y) {
    const double u = std::clamp((y - yl) / (yh - yl), -0.01, 1.01);
    return plot.y + plot.h - 1 - int(std::lround(u * (plot.h - 1)));
  };
  c.text(pad, pad, spec.title, colors::kText, sc);
  c.text(pad, pad + th + pad, spec.y_label, colors::kAxis, sc);
  for (std::size_t i = 0; i < yt.size(); ++i) {
    const int y = py(ypos[i]);
    c.fill_rect(plot.x, y, plot.w, 1, colors::kGrid);
    const std::string& l = ylabels[i];
    c.text(plot.x - 3 * sc - font::text_width(l, sc), y - th / 2, l, colors::kText, sc);
  }
  for (double v : xt) {
    const int x = px(v);
    c.fill_rect(x, plot.y, 1, plot.h, colors::kGrid);
    const std::string l = format_tick(v, xstep);
    const int w = font::text_width(l, sc);
    c.text(std::clamp(x - w / 2, 0, spec.width - w), plot.y + plot.h + 3 * sc, l, colors::kText, sc);
  }
  const std::string& xlab = spec.x_label;
  c.text(plot.x + (plot.w - font::text_width(xlab, sc)) / 2, plot.y + plot.h + 3 * sc + th + pad, xlab,
         colors::kAxis, sc);
  c.outline_rect(plot.x - 1, plot.y - 1, plot.w + 2, plot.h + 2, colors::kAxis);
  if (empty) {
    const std::string msg = "no finite values";
    c.text(plot.x + (plot.w - font::text_width(msg, sc)) / 2, plot.y + plot.h / 2 - th / 2, msg, colors::kAxis, sc);
  }

  const int lw = std::max(1, sc) + 1;
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const Rgb8 col = series_color(int(k));
    const int t = s.thickness > 0 ? s.thickness : lw;
    std::size_t n_finite = 0;
    for (std::size_t i = 0; i < s.x.size(); ++i) n_finite += finite_point(s, i);
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!finite_point(s, i)) continue;
      const bool prev = i > 0 && finite_point(s, i - 1), next = i + 1 < s.x.size() && finite_point(s, i + 1);
      if (prev) c.line(px(s.x[i - 1]), py(s.y[i - 1]), px(s.x[i]), py(s.y[i]), col, t);
      // Markers where there are few points, and on points with no line through them.
      if (n_finite <= 40 || (!prev && !next)) c.fill_rect(px(s.x[i]) - 2 * sc, py(s.y[i]) - 2 * sc, 4 * sc + 1, 4 * sc + 1, col);
    }
  }
  // Legend: a short line in the series' colour and its name.
  int ly = plot.y;
  for (std::size_t k = 0; k < series.size(); ++k) {
    const int lx = plot.x + plot.w + pad + 2;
    const int t = series[k].thickness > 0 ? series[k].thickness : lw;
    c.fill_rect(lx, ly + th / 2 - t / 2, 3 * th, t, series_color(int(k)));
    c.text(lx + 3 * th + th / 2, ly, series[k].name, colors::kText, sc);
    ly += th + 2 * pad / 3 + sc;
  }
  if (log_axis) yl = std::pow(10.0, yl), yh = std::pow(10.0, yh);
  ci.x_lo = xl, ci.x_hi = xh, ci.y_lo = yl, ci.y_hi = yh, ci.x_ticks = xt, ci.y_ticks = yt, ci.plot = plot;
  if (info) *info = ci;
  return c.take();
}

}  // namespace

}  // namespace mondi
