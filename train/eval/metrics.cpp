#include "train/eval/metrics.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace mondi::eval {

EvalRange parse_eval_range(const std::string& text) {
  if (text == "void") return kVoidRange;
  if (text == "kitti") return kKittiRange;
  std::size_t comma = text.find(',');
  if (comma != std::string::npos) {
    try {
      std::size_t a = 0, b = 0;
      std::string s0 = text.substr(0, comma), s1 = text.substr(comma + 1);
      double lo = std::stod(s0, &a), hi = std::stod(s1, &b);
      if (a == s0.size() && b == s1.size() && lo >= 0 && hi > lo && std::isfinite(hi)) return {lo, hi};
    } catch (const std::exception&) {
    }
  }
  throw std::invalid_argument("evaluation range '" + text +
                              "' is not 'void', 'kitti' or 'MIN,MAX' with 0 <= MIN < MAX (metres)");
}

namespace {
std::vector<double> values(const Tensor& t) { return t.to_vector(); }
void check_pair(const Tensor& pred, const Tensor& gt) {
  if (!pred.defined() || !gt.defined() || pred.rank() != 2 || gt.rank() != 2)
    throw std::invalid_argument("evaluate_depth: prediction and ground truth must be [H][W] maps");
  if (pred.shape() != gt.shape())
    throw std::invalid_argument("evaluate_depth: prediction " + shape_str(pred.shape()) +
                                " and ground truth " + shape_str(gt.shape()) + " differ in size");
}
// The reference compares float32 maps against Python floats, i.e. in float32 (0.2f is not > 0.2f).
struct Counter {
  EvalRange r;
  bool f32;
  bool operator()(double g) const {
    if (f32) return float(g) > 0.f && float(g) > float(r.min_depth) && float(g) < float(r.max_depth);
    return g > 0 && g > r.min_depth && g < r.max_depth;
  }
};
}  // namespace

DepthMetrics evaluate_depth(const Tensor& pred, const Tensor& gt, EvalRange range) {
  check_pair(pred, gt);
  const std::vector<double> d = values(pred), g = values(gt);
  const Counter counted{range, gt.dtype() == DType::F32};
  DepthMetrics m;
  double sa = 0, ss = 0, sia = 0, sis = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (!counted(g[i])) continue;
    if (!std::isfinite(d[i]))
      throw std::invalid_argument("evaluate_depth: the prediction is not finite at pixel " + std::to_string(i) +
                                  " (row " + std::to_string(i / pred.dim(1)) + ")");
    ++m.n_pixels;
    if (d[i] <= 0) ++m.n_nonpositive;
    const double e = 1000.0 * d[i] - 1000.0 * g[i];
    const double ie = 1.0 / (0.001 * g[i]) - 1.0 / (0.001 * d[i]);
    sa += std::fabs(e);
    ss += e * e;
    sia += std::fabs(ie);
    sis += ie * ie;
  }
  if (m.n_pixels == 0) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    m.mae = m.rmse = m.imae = m.irmse = nan;
    return m;
  }
  const double n = double(m.n_pixels);
  m.mae = sa / n;
  m.rmse = std::sqrt(ss / n);
  m.imae = sia / n;
  m.irmse = std::sqrt(sis / n);
  return m;
}

Tensor abs_error_map(const Tensor& pred, const Tensor& gt, EvalRange range, Tensor* mask) {
  check_pair(pred, gt);
  const std::vector<double> d = values(pred), g = values(gt);
  const Counter counted{range, gt.dtype() == DType::F32};
  Tensor out = Tensor::zeros(gt.shape()), msk = Tensor::zeros(gt.shape());
  float* o = out.data<float>();
  float* k = msk.data<float>();
  for (std::size_t i = 0; i < g.size(); ++i)
    if (counted(g[i])) {
      o[i] = float(std::fabs(d[i] - g[i]));
      k[i] = 1.f;
    }
  if (mask) *mask = msk;
  return out;
}

MetricSummary summarize(const std::vector<DepthMetrics>& per_image) {
  MetricSummary s;
  double m[4] = {0, 0, 0, 0}, q[4] = {0, 0, 0, 0};
  for (const DepthMetrics& x : per_image) {
    if (x.n_pixels == 0) {
      ++s.n_skipped;
      continue;
    }
    ++s.n_images;
    const double v[4] = {x.mae, x.rmse, x.imae, x.irmse};
    for (int j = 0; j < 4; ++j) m[j] += v[j];
    s.mean.n_pixels += x.n_pixels;
    s.mean.n_nonpositive += x.n_nonpositive;
  }
  if (s.n_images == 0) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    s.mean.mae = s.mean.rmse = s.mean.imae = s.mean.irmse = nan;
    s.std = s.mean;
    return s;
  }
  for (double& v : m) v /= double(s.n_images);
  for (const DepthMetrics& x : per_image) {
    if (x.n_pixels == 0) continue;
    const double v[4] = {x.mae, x.rmse, x.imae, x.irmse};
    for (int j = 0; j < 4; ++j) q[j] += (v[j] - m[j]) * (v[j] - m[j]);
  }
  s.mean.mae = m[0];
  s.mean.rmse = m[1];
  s.mean.imae = m[2];
  s.mean.irmse = m[3];
  s.std.mae = std::sqrt(q[0] / double(s.n_images));
  s.std.rmse = std::sqrt(q[1] / double(s.n_images));
  s.std.imae = std::sqrt(q[2] / double(s.n_images));
  s.std.irmse = std::sqrt(q[3] / double(s.n_images));
  s.std.n_pixels = s.mean.n_pixels;
  return s;
}

}  // namespace mondi::eval
