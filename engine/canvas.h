#pragma once
// An RGB8 drawing surface over Image8 (engine/png.h) for the pictures the tools write: filled
// rectangles, blits, lines, text in the built-in bitmap font (engine/bitmap_font.h) and turbo colour
// bars with tick labels. Everything is integer arithmetic on pixels, so a picture has the same bytes
// on every run. Drawing outside the canvas is clipped.
#include <string>
#include <string_view>
#include <vector>

#include "engine/colormap.h"
#include "engine/png.h"

namespace mondi {

namespace colors {
constexpr Rgb8 kBlack{0, 0, 0}, kWhite{255, 255, 255}, kText{20, 20, 20}, kGrid{225, 225, 225},
    kAxis{90, 90, 90}, kPanelBg{236, 236, 236};
}  // namespace colors

class Canvas {
 public:
  Canvas(int width, int height, Rgb8 background = colors::kWhite);
  explicit Canvas(Image8 image);  // takes an RGB image (C = 3)
  int width() const { return img_.W; }
  int height() const { return img_.H; }
  const Image8& image() const { return img_; }
  Image8 take() { return std::move(img_); }

  void set(int x, int y, Rgb8 c);  // ignored outside
  Rgb8 get(int x, int y) const;    // throws outside
  void fill_rect(int x, int y, int w, int h, Rgb8 c);
  void outline_rect(int x, int y, int w, int h, Rgb8 c);  // one-pixel border inside the rectangle
  // Copies `src` (C = 1 grey or 3 RGB) with its top-left corner at (x, y).
  void blit(const Image8& src, int x, int y);
  // Line from (x0, y0) to (x1, y1), both ends included (Bresenham); thickness t draws a t×t square
  // per point.
  void line(int x0, int y0, int x1, int y1, Rgb8 c, int thickness = 1);
  // Text with its top-left corner at (x, y) at integer `scale`; returns the width drawn
  // (font::text_width). No line breaks.
  int text(int x, int y, std::string_view s, Rgb8 c, int scale = 1);

 private:
  Image8 img_;
};

// Tick values for an axis over [lo, hi]: the multiples of a step of 1, 2 or 5 × 10^k that lie in
// [lo, hi], with the smallest such step that gives at most max_ticks ticks (at least 2 when the range
// allows). Multiples are computed as k·step (no accumulated rounding); −0 is returned as 0.
std::vector<double> nice_ticks(double lo, double hi, int max_ticks);
// The step nice_ticks chose for these arguments.
double nice_step(double lo, double hi, int max_ticks);
// A tick label with as many decimals as `step` needs ("0.25", "2", "1e+04" for huge values).
std::string format_tick(double v, double step);
// A number with `digits` significant digits, for titles ("1.23", "0.0456", "1230").
std::string format_value(double v, int digits = 3);

// A horizontal turbo colour bar: a title line, a bar_width × bar_height gradient running from lo
// (left) to hi (right) (colours as colorize(): t = (v − lo)/(hi − lo), flipped when invert), tick
// marks below it and their labels. Ticks come from nice_ticks, as many as fit without the labels
// touching.
struct ColorBarSpec {
  std::string title;  // e.g. "depth (m) 0.52 - 4.31"
  double lo = 0, hi = 1;
  bool invert = false;
  int bar_width = 200, bar_height = 10;
  int scale = 1;  // text scale
};
struct ColorBarTicks {
  std::vector<double> values;
  std::vector<int> x;  // pixel column of each tick in the returned image
};
// The colour bar as its own image (white background); `ticks` (optional) receives what was drawn.
Image8 draw_colorbar(const ColorBarSpec& spec, ColorBarTicks* ticks = nullptr);

// A legend of coloured swatches with names, one entry per line.
struct LegendEntry {
  std::string name;
  Rgb8 color;
};
Image8 draw_legend(const std::string& title, const std::vector<LegendEntry>& entries, int scale = 1);

}  // namespace mondi
