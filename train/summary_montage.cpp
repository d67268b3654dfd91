#include "train/summary_montage.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "engine/canvas.h"
#include "engine/colormap.h"

namespace mondi::train {

namespace {

Tensor as_map(const Tensor& t, int64_t H, int64_t W) {
  if (!t.defined()) return t;
  if (t.numel() != H * W)
    throw std::invalid_argument("summary: a map of " + shape_str(t.shape()) + " for an image of " + std::to_string(H) +
                                "x" + std::to_string(W));
  return t.reshape({H, W});
}

struct Size {
  int64_t H = 0, W = 0;
};

Size size_of(const SummaryMaps& m) {
  if (m.image.defined()) return {m.image.dim(0), m.image.dim(1)};
  for (const Tensor* t : {&m.student, &m.sparse, &m.distilled, &m.ground_truth, &m.monitor})
    if (t->defined() && t->rank() >= 2) return {t->dim(0), t->dim(1)};
  throw std::invalid_argument("summary: no map to draw");
}

// |student − gt| where gt > 0 (0 elsewhere) and the mask of those pixels.
std::pair<Tensor, Tensor> error_map(const SummaryMaps& m, Size s) {
  const Tensor g = as_map(m.ground_truth, s.H, s.W), d = as_map(m.student, s.H, s.W);
  const std::vector<double> gv = g.to_vector(), dv = d.to_vector();
  std::vector<float> err(gv.size(), 0.0f), mask(gv.size(), 0.0f);
  for (std::size_t i = 0; i < gv.size(); ++i)
    if (gv[i] > 0 && std::isfinite(gv[i])) err[i] = float(std::abs(dv[i] - gv[i])), mask[i] = 1.0f;
  return {Tensor::from({s.H, s.W}, err), Tensor::from({s.H, s.W}, mask)};
}

bool has_error(const SummaryMaps& m) { return m.ground_truth.defined() && m.student.defined(); }

std::string teacher_label(const SummaryMaps& m, std::size_t i) {
  std::string l = "teacher " + std::to_string(i);
  if (i < m.teacher_names.size() && m.teacher_names[i] != l) l += ": " + m.teacher_names[i].substr(0, 20);
  return l;
}

std::string legend_name(const SummaryMaps& m, std::size_t i) {
  return i < m.teacher_names.size() ? m.teacher_names[i].substr(0, 20) : "teacher " + std::to_string(i);
}

int64_t count_valid(const Tensor& t) {
  int64_t n = 0;
  for (double v : t.to_vector()) n += v > 0 && std::isfinite(v);
  return n;
}

double mean_of(const Tensor& t) {
  const std::vector<double> v = t.to_vector();
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / double(v.size());
}

}  // namespace

ValueRange summary_depth_range(const SummaryMaps& m) {
  std::vector<const Tensor*> maps{&m.sparse, &m.distilled, &m.student, &m.ground_truth};
  for (const Tensor& t : m.teachers) maps.push_back(&t);
  return depth_color_range(maps, m.fallback_lo, m.fallback_hi);
}

ValueRange summary_error_range(const SummaryMaps& m) {
  if (!has_error(m)) return {0, 0.01, 0};
  const auto [err, mask] = error_map(m, size_of(m));
  const std::vector<double> e = err.to_vector(), k = mask.to_vector();
  std::vector<double> kept;
  for (std::size_t i = 0; i < e.size(); ++i)
    if (k[i] > 0) kept.push_back(e[i]);
  if (kept.empty()) return {0, 0.01, 0};
  return {0, std::max(percentile_of(kept, 0.98), 0.01), int64_t(kept.size())};
}

std::vector<std::string> summary_panel_labels(const SummaryMaps& m) {
  std::vector<std::string> l;
  if (m.image.defined()) l.push_back("image");
  if (m.sparse.defined()) l.push_back("sparse points (" + std::to_string(count_valid(m.sparse)) + ")");
  for (std::size_t i = 0; i < m.teachers.size(); ++i) l.push_back(teacher_label(m, i));
  if (m.distilled.defined()) l.push_back("distilled depth");
  if (!m.winner.empty()) l.push_back("winning teacher");
  if (m.monitor.defined()) l.push_back("Q (monitor), mean " + format_value(mean_of(m.monitor), 3));
  if (m.student.defined()) l.push_back("student");
  if (m.ground_truth.defined()) l.push_back("ground truth");
  if (has_error(m)) {
    const auto [err, mask] = error_map(m, size_of(m));
    const std::vector<double> e = err.to_vector(), k = mask.to_vector();
    double s = 0, n = 0;
    for (std::size_t i = 0; i < e.size(); ++i) s += e[i] * k[i], n += k[i];
    l.push_back("|student - gt|, MAE " + (n > 0 ? format_value(s / n, 3) + " m" : std::string("-")));
  }
  return l;
}

Image8 summary_montage(const SummaryMaps& m, MontageLayout* layout) {
  const Size s = size_of(m);
  const int k = std::clamp(int(256 / std::max<int64_t>(s.W, 1)), 1, 4);
  const int panel_w = int(s.W) * k, ts = panel_w >= 400 ? 2 : 1;
  const ValueRange dr = summary_depth_range(m);
  const std::vector<std::string> labels = summary_panel_labels(m);
  std::vector<Panel> panels;
  std::size_t li = 0;
  auto add = [&](Image8 img) { panels.push_back({labels[li++], std::move(img)}); };
  auto depth = [&](const Tensor& t, int radius = 0, Rgb8 bg = {0, 0, 0}) {
    return depth_image(as_map(t, s.H, s.W), dr.lo, dr.hi, k, radius, bg);
  };
  if (m.image.defined()) add(upscale_nearest(rgb_tensor_to_image(m.image, 1.0), k));
  if (m.sparse.defined()) add(depth(m.sparse, 1, {48, 48, 48}));
  for (const Tensor& t : m.teachers) add(depth(t));
  if (m.distilled.defined()) add(depth(m.distilled));
  const int M = int(m.teachers.size());
  if (!m.winner.empty()) {
    if (int64_t(m.winner.size()) != s.H * s.W) throw std::invalid_argument("summary: winner map of the wrong size");
    Canvas c(int(s.W) * k, int(s.H) * k, colors::kBlack);
    for (int64_t p = 0; p < s.H * s.W; ++p)
      if (const int t = m.winner[std::size_t(p)]; t >= 0)
        c.fill_rect(int(p % s.W) * k, int(p / s.W) * k, k, k, colormap_turbo((t + 0.5) / std::max(M, 1)));
    add(c.take());
  }
  if (m.monitor.defined()) add(value_image(as_map(m.monitor, s.H, s.W), 0.0, 1.0, nullptr, k));
  if (m.student.defined()) add(depth(m.student));
  if (m.ground_truth.defined()) add(depth(m.ground_truth));
  ValueRange er;
  if (has_error(m)) {
    er = summary_error_range(m);
    const auto [err, mask] = error_map(m, s);
    add(value_image(err, er.lo, er.hi, &mask, k));
  }

  MontageOptions opt;
  opt.text_scale = ts;
  opt.columns = std::min(int(panels.size()), std::clamp(2600 / std::max(panel_w, 1), 2, 4));
  opt.title = "step " + std::to_string(m.step) + ": depth colours span " + format_value(dr.lo) + " - " +
              format_value(dr.hi) + " m (2nd-98th percentile of this summary's depths)";
  ColorBarSpec bar;
  bar.scale = ts;
  bar.bar_width = 200 * ts;
  bar.bar_height = 10 * ts;
  bar.title = "depth (m), near = red: " + format_value(dr.lo) + " - " + format_value(dr.hi);
  bar.lo = dr.lo, bar.hi = dr.hi, bar.invert = true;
  opt.legends.push_back(draw_colorbar(bar));
  if (has_error(m)) {
    bar.title = "|student - gt| (m): 0 - " + format_value(er.hi);
    bar.lo = 0, bar.hi = er.hi, bar.invert = false;
    opt.legends.push_back(draw_colorbar(bar));
  }
  if (m.monitor.defined()) {
    bar.title = "Q (monitor): 0 - 1";
    bar.lo = 0, bar.hi = 1, bar.invert = false;
    opt.legends.push_back(draw_colorbar(bar));
  }
  if (!m.winner.empty()) {
    std::vector<LegendEntry> e;
    for (int i = 0; i < M; ++i) e.push_back({legend_name(m, std::size_t(i)), colormap_turbo((i + 0.5) / M)});
    e.push_back({"none", colors::kBlack});
    opt.legends.push_back(draw_legend("winning teacher", e, ts));
  }
  return compose_montage(panels, opt, layout);
}

Image8 frame_montage(const FrameMaps& f, MontageLayout* layout, ValueRange* depth_range) {
  SummaryMaps m;
  m.image = f.image, m.sparse = f.sparse, m.student = f.prediction, m.ground_truth = f.ground_truth;
  const Size s = size_of(m);
  ValueRange dr{f.range_lo, f.range_hi, 0};
  if (!(f.range_lo < f.range_hi)) {
    double lo = INFINITY, hi = -INFINITY;
    for (double v : f.prediction.to_vector())
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    dr = depth_color_range({&f.sparse, &f.prediction, &f.ground_truth}, std::isfinite(lo) ? lo : 0.0,
                           std::isfinite(hi) ? hi : 1.0);
  }
  if (depth_range) *depth_range = dr;
  const int k = std::clamp(int(256 / std::max<int64_t>(s.W, 1)), 1, 4);
  const int panel_w = int(s.W) * k, ts = panel_w >= 400 ? 2 : 1;
  std::vector<Panel> panels;
  auto depth = [&](const Tensor& t, int radius = 0, Rgb8 bg = {0, 0, 0}) {
    return depth_image(as_map(t, s.H, s.W), dr.lo, dr.hi, k, radius, bg);
  };
  panels.push_back({"image", upscale_nearest(rgb_tensor_to_image(f.image, 1.0), k)});
  panels.push_back({"sparse points (" + std::to_string(count_valid(f.sparse)) + ")", depth(f.sparse, 1, {48, 48, 48})});
  panels.push_back({"predicted depth", depth(f.prediction)});
  MontageOptions opt;
  opt.text_scale = ts;
  ColorBarSpec bar;
  bar.scale = ts, bar.bar_width = 200 * ts, bar.bar_height = 10 * ts;
  bar.title = "depth (m), near = red: " + format_value(dr.lo) + " - " + format_value(dr.hi);
  bar.lo = dr.lo, bar.hi = dr.hi, bar.invert = true;
  opt.legends.push_back(draw_colorbar(bar));
  if (has_error(m)) {
    panels.push_back({"ground truth", depth(f.ground_truth)});
    const ValueRange er = summary_error_range(m);
    const auto [err, mask] = error_map(m, s);
    const std::vector<std::string> labels = summary_panel_labels(m);
    std::string label = labels.back();
    label.replace(0, std::string("|student - gt|").size(), "|prediction - gt|");
    panels.push_back({label, value_image(err, er.lo, er.hi, &mask, k)});
    bar.title = "|prediction - gt| (m): 0 - " + format_value(er.hi);
    bar.lo = 0, bar.hi = er.hi, bar.invert = false;
    opt.legends.push_back(draw_colorbar(bar));
  }
  opt.columns = s.W > 640 ? 3 : int(panels.size());
  opt.title = f.title + (f.title.empty() ? "" : ": ") + "depth colours span " + format_value(dr.lo) + " - " +
              format_value(dr.hi) + " m" +
              (f.range_lo < f.range_hi ? " (given range)" : " (2nd-98th percentile of this frame's depths)");
  return compose_montage(panels, opt, layout);
}

std::vector<std::string> teacher_names_from_lists(const std::vector<std::string>& list_paths) {
  std::vector<std::string> names;
  std::set<std::string> seen;
  bool ok = true;
  for (const std::string& p : list_paths) {
    std::string stem = std::filesystem::path(p).stem().string();
    if (const std::size_t dash = stem.rfind('-'); dash != std::string::npos) stem = stem.substr(dash + 1);
    ok = ok && !stem.empty() && seen.insert(stem).second;
    names.push_back(stem);
  }
  if (!ok)
    for (std::size_t i = 0; i < names.size(); ++i) names[i] = "teacher " + std::to_string(i);
  return names;
}

}  // namespace mondi::train
