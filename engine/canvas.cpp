#include "engine/canvas.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "engine/bitmap_font.h"

namespace mondi {

Canvas::Canvas(int width, int height, Rgb8 background) {
  if (width <= 0 || height <= 0 || int64_t(width) * height > (int64_t(1) << 28))
    throw std::invalid_argument("Canvas: bad size " + std::to_string(width) + "x" + std::to_string(height));
  img_.W = width, img_.H = height, img_.C = 3;
  img_.px.resize(std::size_t(width) * height * 3);
  for (std::size_t i = 0; i < img_.px.size(); i += 3) {
    img_.px[i] = background.r;
    img_.px[i + 1] = background.g;
    img_.px[i + 2] = background.b;
  }
}

Canvas::Canvas(Image8 image) : img_(std::move(image)) {
  if (img_.C != 3 || img_.W <= 0 || img_.H <= 0 || img_.px.size() != std::size_t(img_.W) * img_.H * 3)
    throw std::invalid_argument("Canvas: expected a non-empty RGB image");
}

void Canvas::set(int x, int y, Rgb8 c) {
  if (x < 0 || y < 0 || x >= img_.W || y >= img_.H) return;
  uint8_t* p = &img_.px[(std::size_t(y) * img_.W + x) * 3];
  p[0] = c.r, p[1] = c.g, p[2] = c.b;
}

Rgb8 Canvas::get(int x, int y) const {
  if (x < 0 || y < 0 || x >= img_.W || y >= img_.H)
    throw std::out_of_range("Canvas::get: (" + std::to_string(x) + ", " + std::to_string(y) + ") is outside");
  const uint8_t* p = &img_.px[(std::size_t(y) * img_.W + x) * 3];
  return {p[0], p[1], p[2]};
}

void Canvas::fill_rect(int x, int y, int w, int h, Rgb8 c) {
  const int x0 = std::max(x, 0), y0 = std::max(y, 0);
  const int x1 = std::min<int64_t>(int64_t(x) + w, img_.W), y1 = std::min<int64_t>(int64_t(y) + h, img_.H);
  for (int yy = y0; yy < y1; ++yy)
    for (int xx = x0; xx < x1; ++xx) set(xx, yy, c);
}

void Canvas::outline_rect(int x, int y, int w, int h, Rgb8 c) {
  if (w <= 0 || h <= 0) return;
  fill_rect(x, y, w, 1, c);
  fill_rect(x, y + h - 1, w, 1, c);
  fill_rect(x, y, 1, h, c);
  fill_rect(x + w - 1, y, 1, h, c);
}

void Canvas::blit(const Image8& src, int x, int y) {
  if (src.C != 1 && src.C != 3) throw std::invalid_argument("Canvas::blit: expected a grey or RGB image");
  if (src.px.size() != std::size_t(src.W) * src.H * src.C) throw std::invalid_argument("Canvas::blit: bad image");
  for (int sy = 0; sy < src.H; ++sy)
    for (int sx = 0; sx < src.W; ++sx) {
      const uint8_t* p = &src.px[(std::size_t(sy) * src.W + sx) * src.C];
      set(x + sx, y + sy, src.C == 3 ? Rgb8{p[0], p[1], p[2]} : Rgb8{p[0], p[0], p[0]});
    }
}

void Canvas::line(int x0, int y0, int x1, int y1, Rgb8 c, int thickness) {
  const int t = std::max(thickness, 1), off = (t - 1) / 2;
  const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
  const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  int err = dx + dy;
  for (;;) {
    if (t == 1)
      set(x0, y0, c);
    else
      fill_rect(x0 - off, y0 - off, t, t, c);
    if (x0 == x1 && y0 == y1) break;
    const int e2 = 2 * err;
    if (e2 >= dy) err += dy, x0 += sx;
    if (e2 <= dx) err += dx, y0 += sy;
  }
}

int Canvas::text(int x, int y, std::string_view s, Rgb8 c, int scale) {
  scale = std::max(scale, 1);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const int cx = x + int(i) * font::kCellW * scale;
    for (int gy = 0; gy < font::kGlyphH; ++gy)
      for (int gx = 0; gx < font::kGlyphW; ++gx)
        if (font::ink(s[i], gx, gy)) fill_rect(cx + gx * scale, y + gy * scale, scale, scale, c);
  }
  return font::text_width(s, scale);
}

namespace {

// Index range [first, last] of the multiples of `step` within [lo, hi] (with a small tolerance).
std::pair<int64_t, int64_t> multiples(double lo, double hi, double step) {
  const double tol = 1e-9;
  return {int64_t(std::ceil(lo / step - tol)), int64_t(std::floor(hi / step + tol))};
}

}  // namespace

double nice_step(double lo, double hi, int max_ticks) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo)) return 0;
  if (hi - lo < 1e-290 || std::max(std::abs(lo), std::abs(hi)) / (hi - lo) > 1e12) return 0;  // beyond double resolution
  max_ticks = std::max(max_ticks, 1);
  int e = int(std::floor(std::log10((hi - lo) / max_ticks))) - 1;
  for (;; ++e)
    for (double m : {1.0, 2.0, 5.0}) {
      const double step = m * std::pow(10.0, e);
      const auto [a, b] = multiples(lo, hi, step);
      if (b - a + 1 <= max_ticks) return step;
    }
}

std::vector<double> nice_ticks(double lo, double hi, int max_ticks) {
  const double step = nice_step(lo, hi, max_ticks);
  if (step == 0) return std::isfinite(lo) ? std::vector<double>{lo} : std::vector<double>{};
  std::vector<double> out;
  const auto [a, b] = multiples(lo, hi, step);
  for (int64_t k = a; k <= b; ++k) out.push_back(k == 0 ? 0.0 : double(k) * step);
  return out;
}

std::string format_tick(double v, double step) {
  char buf[48];
  if (!std::isfinite(v)) return v > 0 ? "inf" : v < 0 ? "-inf" : "nan";
  if (std::abs(v) >= 1e6 || (step > 0 && step < 1e-6)) {
    std::snprintf(buf, sizeof buf, "%.3g", v);
    return buf;
  }
  const int decimals = step > 0 ? std::max(0, int(std::ceil(-std::log10(step) - 1e-9))) : 3;
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v == 0 ? 0.0 : v);
  return buf;
}

std::string format_value(double v, int digits) {
  char buf[48];
  if (!std::isfinite(v)) return v > 0 ? "inf" : v < 0 ? "-inf" : "nan";
  if (v == 0) return "0";
  const int e = int(std::floor(std::log10(std::abs(v))));
  if (e >= 7 || e < -5) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  } else {
    std::snprintf(buf, sizeof buf, "%.*f", std::max(0, digits - 1 - e), v);
  }
  return buf;
}

Image8 draw_colorbar(const ColorBarSpec& s, ColorBarTicks* ticks_out) {
  if (!(s.lo < s.hi) || !std::isfinite(s.lo) || !std::isfinite(s.hi))
    throw std::invalid_argument("draw_colorbar: the range needs lo < hi (got " + std::to_string(s.lo) + ", " +
                                std::to_string(s.hi) + ")");
  const int sc = std::max(s.scale, 1), bw = std::max(s.bar_width, 2), bh = std::max(s.bar_height, 1);
  // The densest ticks whose labels keep a character's gap between them.
  std::vector<double> ticks;
  std::vector<std::string> labels;
  auto tick_x = [&](double v) { return int(std::lround((v - s.lo) / (s.hi - s.lo) * (bw - 1))); };
  for (int n = 10; n >= 2; --n) {
    ticks = nice_ticks(s.lo, s.hi, n);
    const double step = nice_step(s.lo, s.hi, n);
    labels.clear();
    for (double v : ticks) labels.push_back(format_tick(v, step));
    bool fits = true;
    for (std::size_t i = 1; i < ticks.size(); ++i) {
      const int gap = tick_x(ticks[i]) - tick_x(ticks[i - 1]);
      const int need = (font::text_width(labels[i - 1], sc) + font::text_width(labels[i], sc)) / 2 + font::kCellW * sc;
      if (gap < need) fits = false;
    }
    if (fits) break;
  }
  int margin = 2 * sc;
  for (const std::string& l : labels) margin = std::max(margin, (font::text_width(l, sc) + 1) / 2 + 2);
  const int pad = 2 * sc, th = font::text_height(sc);
  const int W = std::max(bw + 2 * margin, font::text_width(s.title, sc) + 2 * pad);
  const int bar_y = pad + th + 2 * sc, tick_len = 3 * sc;
  const int H = bar_y + bh + tick_len + sc + th + pad;
  Canvas c(W, H);
  c.text(pad, pad, s.title, colors::kText, sc);
  for (int i = 0; i < bw; ++i) {
    const double u = double(i) / double(bw - 1);
    c.fill_rect(margin + i, bar_y, 1, bh, colormap_turbo(s.invert ? 1.0 - u : u));
  }
  c.outline_rect(margin - 1, bar_y - 1, bw + 2, bh + 2, colors::kAxis);
  if (ticks_out) *ticks_out = {};
  for (std::size_t i = 0; i < ticks.size(); ++i) {
    const int x = margin + tick_x(ticks[i]);
    c.fill_rect(x, bar_y + bh, std::max(1, sc / 2), tick_len, colors::kAxis);
    const int w = font::text_width(labels[i], sc);
    const int lx = std::clamp(x - w / 2, 0, W - w);
    c.text(lx, bar_y + bh + tick_len + sc, labels[i], colors::kText, sc);
    if (ticks_out) ticks_out->values.push_back(ticks[i]), ticks_out->x.push_back(x);
  }
  return c.take();
}

Image8 draw_legend(const std::string& title, const std::vector<LegendEntry>& entries, int scale) {
  const int sc = std::max(scale, 1), pad = 2 * sc, th = font::text_height(sc), row = th + 3 * sc;
  int W = font::text_width(title, sc) + 2 * pad;
  for (const LegendEntry& e : entries) W = std::max(W, pad + th + 2 * sc + font::text_width(e.name, sc) + pad);
  const int H = pad + (title.empty() ? 0 : row) + int(entries.size()) * row + pad;
  Canvas c(W, std::max(H, 1));
  int y = pad;
  if (!title.empty()) c.text(pad, y, title, colors::kText, sc), y += row;
  for (const LegendEntry& e : entries) {
    c.fill_rect(pad, y, th, th, e.color);
    c.outline_rect(pad, y, th, th, colors::kAxis);
    c.text(pad + th + 2 * sc, y, e.name, colors::kText, sc);
    y += row;
  }
  return c.take();
}

}  // namespace mondi
