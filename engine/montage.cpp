#include "engine/montage.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "engine/bitmap_font.h"
#include "engine/canvas.h"
#include "engine/colormap.h"

namespace mondi {

Image8 compose_montage(const std::vector<Panel>& panels, const MontageOptions& opt, MontageLayout* layout) {
  const int n = int(panels.size()), sc = std::max(opt.text_scale, 1), pad = std::max(opt.pad, 0);
  const int cols = n == 0 ? 0 : std::clamp(opt.columns, 1, n), rows = cols == 0 ? 0 : (n + cols - 1) / cols;
  const int th = font::text_height(sc), label_h = th + 2 * sc;
  int cell_w = 0, cell_h = 0;
  for (const Panel& p : panels) {
    cell_w = std::max({cell_w, p.image.W, font::text_width(p.label, sc)});
    cell_h = std::max(cell_h, p.image.H);
  }
  cell_h += label_h;
  const int grid_w = cols * cell_w + (cols + 1) * pad;
  const int title_h = opt.title.empty() ? 0 : th + 2 * pad;
  int W = std::max({grid_w, opt.title.empty() ? 0 : font::text_width(opt.title, sc) + 2 * pad, 1});
  for (const Image8& l : opt.legends) W = std::max(W, l.W + 2 * pad);
  // Legends flow left to right below the grid, starting a new line when the next would not fit.
  const int grid_h = rows * cell_h + (rows + 1) * pad;
  std::vector<Rect> legend_at;
  int lx = pad, ly = title_h + grid_h, line_h = 0;
  for (const Image8& l : opt.legends) {
    if (lx > pad && lx + l.W + pad > W) lx = pad, ly += line_h + pad, line_h = 0;
    legend_at.push_back({lx, ly, l.W, l.H});
    lx += l.W + 2 * pad;
    line_h = std::max(line_h, l.H);
  }
  const int H = std::max(ly + line_h + (opt.legends.empty() ? 0 : pad), 1);
  Canvas c(W, H);
  if (!opt.title.empty()) c.text(pad, pad, opt.title, colors::kText, sc);
  MontageLayout lay;
  lay.columns = cols, lay.rows = rows;
  for (int i = 0; i < n; ++i) {
    const int x = pad + (i % cols) * (cell_w + pad), y = title_h + pad + (i / cols) * (cell_h + pad);
    c.text(x, y + sc, panels[i].label, colors::kText, sc);
    lay.labels.push_back({x, y + sc, font::text_width(panels[i].label, sc), th});
    const Rect r{x, y + label_h, panels[i].image.W, panels[i].image.H};
    c.fill_rect(x, y + label_h, cell_w, cell_h - label_h, colors::kPanelBg);
    c.blit(panels[i].image, r.x, r.y);
    lay.panels.push_back(r);
  }
  for (std::size_t i = 0; i < opt.legends.size(); ++i) c.blit(opt.legends[i], legend_at[i].x, legend_at[i].y);
  lay.legends = legend_at;
  if (layout) *layout = std::move(lay);
  return c.take();
}

Image8 upscale_nearest(const Image8& img, int k) {
  if (k <= 1) return img;
  Image8 out{img.H * k, img.W * k, img.C, std::vector<uint8_t>(std::size_t(img.H) * k * img.W * k * img.C)};
  for (int y = 0; y < out.H; ++y)
    for (int x = 0; x < out.W; ++x)
      for (int ch = 0; ch < img.C; ++ch)
        out.px[(std::size_t(y) * out.W + x) * img.C + ch] = img.px[(std::size_t(y / k) * img.W + x / k) * img.C + ch];
  return out;
}

Image8 rgb_tensor_to_image(const Tensor& hw3, double max_value) {
  if (!hw3.defined() || hw3.rank() != 3 || hw3.dim(2) != 3)
    throw std::invalid_argument("rgb_tensor_to_image: expected [H][W][3], got " + shape_str(hw3.shape()));
  const std::vector<double> v = hw3.to_vector();
  Image8 img{int(hw3.dim(0)), int(hw3.dim(1)), 3, std::vector<uint8_t>(v.size())};
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double u = std::isfinite(v[i]) ? v[i] / max_value * 255.0 + 0.5 : 0.0;
    img.px[i] = uint8_t(std::clamp(u, 0.0, 255.0));
  }
  return img;
}

namespace {

void check_map(const Tensor& m, const char* what) {
  if (!m.defined() || m.rank() != 2) throw std::invalid_argument(std::string(what) + ": expected a [H][W] map");
}

}  // namespace

Image8 depth_image(const Tensor& depth_hw, double lo, double hi, int k, int point_radius, Rgb8 background) {
  check_map(depth_hw, "depth_image");
  if (!(lo < hi)) throw std::invalid_argument("depth_image: the range needs lo < hi");
  k = std::max(k, 1);
  const int H = int(depth_hw.dim(0)), W = int(depth_hw.dim(1));
  const std::vector<double> d = depth_hw.to_vector();
  Canvas c(W * k, H * k, background);
  const int r = std::max(point_radius, 0), side = (2 * r + 1) * k;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double v = d[std::size_t(y) * W + x];
      if (!(v > 0) || !std::isfinite(v)) continue;
      const Rgb8 col = colormap_turbo((hi - v) / (hi - lo));
      if (r == 0)
        c.fill_rect(x * k, y * k, k, k, col);
      else
        c.fill_rect(x * k + k / 2 - side / 2, y * k + k / 2 - side / 2, side, side, col);
    }
  return c.take();
}

Image8 value_image(const Tensor& map_hw, double lo, double hi, const Tensor* mask, int k) {
  check_map(map_hw, "value_image");
  return upscale_nearest(colorize(map_hw, lo, hi, mask, false), std::max(k, 1));
}

double percentile_of(std::vector<double> values, double p) {
  if (values.empty()) throw std::invalid_argument("percentile_of: no values");
  std::sort(values.begin(), values.end());
  return values[std::size_t(std::lround(std::clamp(p, 0.0, 1.0) * double(values.size() - 1)))];
}

ValueRange percentile_range(const std::vector<const Tensor*>& maps, double p_lo, double p_hi) {
  std::vector<double> v;
  for (const Tensor* m : maps) {
    if (!m || !m->defined()) continue;
    for (double x : m->to_vector())
      if (x > 0 && std::isfinite(x)) v.push_back(x);
  }
  ValueRange r;
  r.count = int64_t(v.size());
  if (v.empty()) return r;
  std::sort(v.begin(), v.end());
  r.lo = percentile_of(v, p_lo), r.hi = percentile_of(v, p_hi);
  return r;
}

ValueRange depth_color_range(const std::vector<const Tensor*>& maps, double fallback_lo, double fallback_hi) {
  ValueRange r = percentile_range(maps, 0.02, 0.98);
  if (r.count == 0) r.lo = fallback_lo, r.hi = fallback_hi;
  if (r.hi - r.lo < 0.01) {
    const double mid = 0.5 * (r.lo + r.hi);
    r.lo = std::max(0.0, mid - 0.005);
    r.hi = r.lo + 0.01;
  }
  return r;
}

}  // namespace mondi
