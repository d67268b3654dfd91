#include "train/eval/eval_montage.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "engine/canvas.h"
#include "engine/colormap.h"

namespace mondi::eval {

namespace {

constexpr Rgb8 kNotBeaten{96, 96, 96};

// The pixels congruence.h counts (its beats-all share is what the last panel shows).
bool counted(double g, const EvalRange& r) { return g > 0 && g > r.min_depth && g < r.max_depth; }

// Pixel (x, y) of the result is pixel (f·x, f·y) of t ([H][W] or [H][W][C]).
Tensor subsample(const Tensor& t, int f) {
  if (f == 1) return t;
  const int64_t H = t.dim(0), W = t.dim(1), C = t.rank() == 3 ? t.dim(2) : 1;
  const int64_t h = (H + f - 1) / f, w = (W + f - 1) / f;
  const std::vector<double> v = t.to_vector();
  std::vector<float> out(std::size_t(h * w * C));
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x)
      for (int64_t c = 0; c < C; ++c)
        out[std::size_t((y * w + x) * C + c)] = float(v[std::size_t((y * f * W + x * f) * C + c)]);
  return t.rank() == 3 ? Tensor::from({h, w, C}, out) : Tensor::from({h, w}, out);
}

// Pixel (x, y) of the result is the first valid (finite, > 0) point of the f×f block at (f·x, f·y) of
// t ([H][W]), in row order, or 0: no sparse point is lost to the subsampling.
Tensor subsample_points(const Tensor& t, int f) {
  if (f == 1) return t;
  const int64_t H = t.dim(0), W = t.dim(1), h = (H + f - 1) / f, w = (W + f - 1) / f;
  const std::vector<double> v = t.to_vector();
  std::vector<float> out(std::size_t(h * w), 0.0f);
  for (int64_t y = 0; y < H; ++y)
    for (int64_t x = 0; x < W; ++x) {
      const double d = v[std::size_t(y * W + x)];
      float& o = out[std::size_t((y / f) * w + x / f)];
      if (d > 0 && std::isfinite(d) && o == 0.0f) o = float(d);
    }
  return Tensor::from({h, w}, out);
}

// A per-pixel category map (−1 = black) drawn at the subsampled size.
Image8 category_image(const std::vector<int>& cat, int64_t H, int64_t W, int f,
                      const std::vector<Rgb8>& palette) {
  const int h = int((H + f - 1) / f), w = int((W + f - 1) / f);
  Canvas c(w, h, colors::kBlack);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (const int k = cat[std::size_t(int64_t(y) * f * W + int64_t(x) * f)]; k >= 0) c.set(x, y, palette[std::size_t(k)]);
  return c.take();
}

struct Checked {  // one frame's maps as [H][W]
  int64_t H = 0, W = 0;
  Tensor sparse, student, gt;
  std::vector<Tensor> teachers;
  Tensor error, error_mask;  // metrics.h abs_error_map of the student
};

Checked check_frame(const EvalFrame& fr, std::size_t n_teachers, const EvalRange& range) {
  const std::string who = "montage: frame " + fr.name + ": ";
  if (!fr.image.defined() || fr.image.rank() != 3 || fr.image.dim(2) != 3)
    throw std::invalid_argument(who + "the image is not [H][W][3]");
  Checked c;
  c.H = fr.image.dim(0), c.W = fr.image.dim(1);
  auto map = [&](const Tensor& t, const std::string& what) {
    if (!t.defined() || t.numel() != c.H * c.W)
      throw std::invalid_argument(who + what + " is " + (t.defined() ? shape_str(t.shape()) : "missing") +
                                  ", the image " + std::to_string(c.H) + "x" + std::to_string(c.W));
    return t.reshape({c.H, c.W});
  };
  c.sparse = map(fr.sparse, "the sparse depth");
  c.student = map(fr.student, "the student's depth");
  c.gt = map(fr.ground_truth, "the ground truth");
  if (fr.teachers.size() != n_teachers)
    throw std::invalid_argument(who + std::to_string(fr.teachers.size()) + " teacher maps for " +
                                std::to_string(n_teachers) + " teacher names");
  for (std::size_t j = 0; j < n_teachers; ++j) c.teachers.push_back(map(fr.teachers[j], "teacher " + std::to_string(j)));
  c.error = abs_error_map(c.student, c.gt, range, &c.error_mask);
  return c;
}

std::string mae_label(const Tensor& pred, const Tensor& gt, const EvalRange& r) {
  const DepthMetrics m = evaluate_depth(pred, gt, r);
  if (m.n_pixels == 0) return "MAE -";
  char b[48];
  std::snprintf(b, sizeof b, "MAE %.0f mm", m.mae);
  return b;
}

}  // namespace

Image8 eval_montage(const std::vector<EvalFrame>& frames, const EvalMontageOptions& opt, MontageLayout* layout) {
  if (frames.empty()) throw std::invalid_argument("montage: no frames");
  if (opt.max_panel_width < 1) throw std::invalid_argument("montage: max_panel_width must be >= 1");
  const std::size_t M = opt.teacher_names.size();
  std::vector<Checked> maps;
  for (const EvalFrame& fr : frames) maps.push_back(check_frame(fr, M, opt.range));

  std::vector<const Tensor*> depths;
  std::vector<double> errors;
  for (const Checked& c : maps) {
    depths.push_back(&c.gt), depths.push_back(&c.student);
    const std::vector<double> e = c.error.to_vector(), k = c.error_mask.to_vector();
    for (std::size_t p = 0; p < e.size(); ++p)
      if (k[p] > 0) errors.push_back(e[p]);
  }
  const ValueRange dr = depth_color_range(depths, opt.range.min_depth, opt.range.max_depth);
  const double err_hi = errors.empty() ? 0.01 : std::max(percentile_of(errors, 0.98), 0.01);

  std::vector<Rgb8> teacher_colors;
  for (std::size_t j = 0; j < M; ++j) teacher_colors.push_back(colormap_turbo((double(j) + 0.5) / double(M)));
  std::vector<Panel> panels;
  int max_f = 1;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Checked& c = maps[i];
    const int f = int((c.W + opt.max_panel_width - 1) / opt.max_panel_width);
    max_f = std::max(max_f, f);
    auto depth = [&](const Tensor& t, int radius = 0, Rgb8 bg = colors::kBlack) {
      return depth_image(subsample(t, f), dr.lo, dr.hi, 1, radius, bg);
    };
    int64_t n_sparse = 0;
    for (double v : c.sparse.to_vector()) n_sparse += v > 0 && std::isfinite(v);
    panels.push_back({"frame " + frames[i].name.substr(0, 40), rgb_tensor_to_image(subsample(frames[i].image, f), 255.0)});
    panels.push_back({"sparse points (" + std::to_string(n_sparse) + ")",
                      depth_image(subsample_points(c.sparse, f), dr.lo, dr.hi, 1, 1, {48, 48, 48})});
    for (std::size_t j = 0; j < M; ++j)
      panels.push_back({opt.teacher_names[j].substr(0, 20) + ", " + mae_label(c.teachers[j], c.gt, opt.range),
                        depth(c.teachers[j])});
    panels.push_back({"student, " + mae_label(c.student, c.gt, opt.range), depth(c.student)});
    panels.push_back({"ground truth", depth(c.gt)});
    const Tensor shown_mask = subsample(c.error_mask, f);
    panels.push_back({"|student - gt|", value_image(subsample(c.error, f), 0.0, err_hi, &shown_mask, 1)});
    if (M == 0) continue;
    const std::vector<double> g = c.gt.to_vector(), s = c.student.to_vector();
    std::vector<std::vector<double>> t;
    for (const Tensor& tj : c.teachers) t.push_back(tj.to_vector());
    std::vector<int> closest(g.size(), -1), beats(g.size(), -1);
    int64_t n_counted = 0, n_beats = 0;
    for (std::size_t p = 0; p < g.size(); ++p) {
      if (!counted(g[p], opt.range)) continue;
      const double es = std::abs(s[p] - g[p]);
      double best = INFINITY;
      bool all = true;
      for (std::size_t j = 0; j < M; ++j) {
        const double ej = std::abs(t[j][p] - g[p]);
        if (ej < best) best = ej, closest[p] = int(j);
        all = all && es < ej;
      }
      if (closest[p] < 0) closest[p] = 0;  // every teacher's error is NaN: the lowest j
      beats[p] = all ? 1 : 0;
      ++n_counted, n_beats += all;
    }
    panels.push_back({"closest teacher to gt", category_image(closest, c.H, c.W, f, teacher_colors)});
    char share[64];
    std::snprintf(share, sizeof share, "student beats all: %.1f%%",
                  n_counted ? 100.0 * double(n_beats) / double(n_counted) : 0.0);
    panels.push_back({share, category_image(beats, c.H, c.W, f, {kNotBeaten, colors::kWhite})});
  }

  MontageOptions mo;
  mo.columns = int(panels.size() / frames.size());
  mo.title = opt.title + (opt.title.empty() ? "" : ": ") + "depth colours span " + format_value(dr.lo) + " - " +
             format_value(dr.hi) + " m (2nd-98th percentile of ground truth and student)" +
             (max_f > 1 ? ", frames shown at 1/" + std::to_string(max_f) : std::string());
  ColorBarSpec bar;
  bar.title = "depth (m), near = red: " + format_value(dr.lo) + " - " + format_value(dr.hi);
  bar.lo = dr.lo, bar.hi = dr.hi, bar.invert = true;
  mo.legends.push_back(draw_colorbar(bar));
  bar.title = "|student - gt| (m): 0 - " + format_value(err_hi);
  bar.lo = 0, bar.hi = err_hi, bar.invert = false;
  mo.legends.push_back(draw_colorbar(bar));
  if (M > 0) {
    std::vector<LegendEntry> e;
    for (std::size_t j = 0; j < M; ++j) e.push_back({opt.teacher_names[j].substr(0, 20), teacher_colors[j]});
    e.push_back({"not counted", colors::kBlack});
    mo.legends.push_back(draw_legend("closest teacher to gt", e, 1));
    mo.legends.push_back(draw_legend("student vs every teacher",
                                     {{"beats every teacher", colors::kWhite},
                                      {"does not", kNotBeaten},
                                      {"not counted", colors::kBlack}},
                                     1));
  }
  return compose_montage(panels, mo, layout);
}

std::vector<std::size_t> spread_frames(std::size_t n, std::size_t count) {
  std::vector<std::size_t> out;
  if (n == 0 || count == 0) return out;
  if (count >= n) {
    for (std::size_t i = 0; i < n; ++i) out.push_back(i);
    return out;
  }
  if (count == 1) return {0};
  for (std::size_t k = 0; k < count; ++k)
    out.push_back(std::size_t(std::llround(double(k) * double(n - 1) / double(count - 1))));
  return out;
}

}  // namespace mondi::eval
