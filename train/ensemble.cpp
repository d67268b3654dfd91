#include "train/ensemble.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "engine/rng.h"
#include "kernels/grid_sample.h"
#include "kernels/pool.h"
#include "kernels/reproject.h"

namespace mondi::train {

EnsembleMethod parse_ensemble_method(const std::string& s) {
  if (s == "mondi") return EnsembleMethod::MonDi;
  if (s == "mondi_no_beta") return EnsembleMethod::MonDiNoBeta;
  if (s == "mean") return EnsembleMethod::Mean;
  if (s == "median") return EnsembleMethod::Median;
  if (s == "random") return EnsembleMethod::Random;
  if (s == "single") return EnsembleMethod::Single;
  if (s == "none") return EnsembleMethod::None;
  throw std::invalid_argument("--ensemble_method: unknown method '" + s +
                              "' (mondi, mondi_no_beta, mean, median, random, single, none)");
}

const char* ensemble_method_name(EnsembleMethod m) {
  switch (m) {
    case EnsembleMethod::MonDi: return "mondi";
    case EnsembleMethod::MonDiNoBeta: return "mondi_no_beta";
    case EnsembleMethod::Mean: return "mean";
    case EnsembleMethod::Median: return "median";
    case EnsembleMethod::Random: return "random";
    case EnsembleMethod::Single: return "single";
    case EnsembleMethod::None: return "none";
  }
  return "?";
}

Tensor view_residual(const Tensor& image_t, const Tensor& depth, const EnsembleView& view, const Tensor& K,
                     kernels::SsimScore score) {
  const int N = int(image_t.dim(0)), H = int(image_t.dim(1)), W = int(image_t.dim(2)), C = int(image_t.dim(3));
  check_same_shape(view.image, image_t, "ensemble view image");
  Tensor coords = Tensor::empty({N, H, W, 2});
  if (view.kind == EnsembleView::Kind::Temporal) {
    check_shape(view.pose, {N, 4, 4}, "ensemble view pose");
    kernels::reproject(N, H, W, depth.data<float>(), K.data<float>(), view.pose.data<float>(), coords.data<float>());
  } else {
    check_shape(view.fb, {N}, "ensemble view focal-baseline");
    kernels::stereo_coords(N, H, W, depth.data<float>(), view.fb.data<float>(), coords.data<float>());
  }
  kernels::SampleGeom g{N, H, W, C, H, W, kernels::Padding::Border};
  Tensor warped = Tensor::empty(image_t.shape());
  kernels::grid_sample(g, view.image.data<float>(), coords.data<float>(), warped.data<float>());
  Tensor s = Tensor::empty({N, H, W, 1});
  kernels::ssim_residual_forward(N, H, W, C, warped.data<float>(), image_t.data<float>(), s.data<float>(), score);
  return s;
}

namespace {

// Z_i per image (docs/reference-behaviour.md §Ensemble step 3 for the code's variant; the paper's absolute k×k variant otherwise).
double sparse_deviation(const EnsembleConfig& cfg, const float* d, const float* z, const float* zdil, int H, int W) {
  const int64_t HW = int64_t(H) * W;
  double acc = 0;
  if (cfg.deviation == SparseDeviation::RelativeDilated) {
    for (int64_t p = 0; p < HW; ++p)
      if (zdil[p] > 0) acc += std::abs(double(d[p]) - zdil[p]) / zdil[p];
    return acc / double(HW);
  }
  const int r = cfg.dilate_kernel / 2;
  int64_t n_points = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const float zv = z[int64_t(y) * W + x];
      if (zv <= 0) continue;
      ++n_points;
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const int yy = std::clamp(y + dy, 0, H - 1), xx = std::clamp(x + dx, 0, W - 1);
          acc += std::abs(double(d[int64_t(yy) * W + xx]) - zv);
        }
    }
  const double k2 = double(cfg.dilate_kernel) * cfg.dilate_kernel;
  return n_points ? acc / (k2 * double(n_points)) : 0.0;
}

}  // namespace

EnsembleResult select_teachers(const EnsembleConfig& cfg, const Tensor& image_t, const std::vector<Tensor>& teachers,
                               const std::vector<EnsembleView>& views, const Tensor& K, const Tensor& sparse,
                               const Tensor& validity, uint64_t seed, uint64_t random_key) {
  check_rank(image_t, 4, "ensemble image");
  const int N = int(image_t.dim(0)), H = int(image_t.dim(1)), W = int(image_t.dim(2));
  const int64_t HW = int64_t(H) * W, P = N * HW;
  const int M = int(teachers.size());
  const Shape map_shape{N, H, W, 1};
  check_shape(sparse, map_shape, "ensemble sparse depth");
  check_shape(validity, map_shape, "ensemble validity map");
  check_shape(K, {N, 3, 3}, "ensemble intrinsics");
  for (auto& t : teachers) check_shape(t, map_shape, "teacher depth");

  EnsembleResult r;
  r.distilled = Tensor::zeros(map_shape);
  r.error = Tensor::zeros(map_shape);
  r.monitor = Tensor::zeros(map_shape);
  r.unsup_weight = Tensor::full(map_shape, 1.0);
  r.winner.assign(P, -1);
  r.wins.assign(M, 0);
  r.beta.assign(size_t(N) * M, 1.0);
  if (cfg.method == EnsembleMethod::None) return r;
  if (M == 0) throw std::invalid_argument("ensemble method '" + std::string(ensemble_method_name(cfg.method)) +
                                          "' needs at least one teacher (--teacher_paths)");
  float* db = r.distilled.data<float>();
  float* eb = r.error.data<float>();
  std::vector<const float*> di(M);  // teacher i's depth map
  for (int i = 0; i < M; ++i) di[i] = teachers[i].data<float>();
  const bool selects = cfg.method == EnsembleMethod::MonDi || cfg.method == EnsembleMethod::MonDiNoBeta;
  auto pick_all = [&](int i) {
    std::copy(di[i], di[i] + P, db);
    std::fill(r.winner.begin(), r.winner.end(), i);
    r.wins[i] += P;
  };

  if (selects && views.empty()) {
    // Warm-up: one random teacher for the whole batch, constant error.
    r.warmup = true;
    pick_all(int(Rng(seed, stream_id("ensemble-warmup")).below(random_key, uint64_t(M))));
    std::fill(eb, eb + P, float(cfg.warmup_error));
  } else if (selects) {
    // P_i: combine views by min (code) or mean (paper).
    std::vector<Tensor> Pi(M);
    for (int i = 0; i < M; ++i) {
      for (size_t v = 0; v < views.size(); ++v) {
        Tensor s = view_residual(image_t, teachers[i], views[v], K, cfg.score);
        if (v == 0) {
          Pi[i] = s;
          continue;
        }
        float* a = Pi[i].data<float>();
        const float* b = s.data<float>();
        const bool take_min = cfg.combine == ViewCombine::Min;
#pragma omp parallel for schedule(static)
        for (int64_t p = 0; p < P; ++p) a[p] = take_min ? std::min(a[p], b[p]) : a[p] + b[p];
      }
      if (cfg.combine == ViewCombine::Mean && views.size() > 1) {
        float* a = Pi[i].data<float>();
        const float nv = float(views.size());
#pragma omp parallel for schedule(static)
        for (int64_t p = 0; p < P; ++p) a[p] /= nv;
      }
    }
    // β_i per image.
    if (cfg.method == EnsembleMethod::MonDi) {
      Tensor zdil = Tensor::empty(map_shape);
      kernels::pool2d_forward(kernels::PoolKind::MinNonZero, N, H, W, 1, cfg.dilate_kernel, sparse.data<float>(),
                              zdil.data<float>(), nullptr);
      // One (image, teacher) pair per iteration: each Z_i is summed in pixel order by one thread.
#pragma omp parallel for schedule(static)
      for (int ni = 0; ni < N * M; ++ni) {
        const int n = ni / M, i = ni % M;
        const double Z = sparse_deviation(cfg, di[i] + n * HW, sparse.data<float>() + n * HW,
                                          zdil.data<float>() + n * HW, H, W);
        r.beta[size_t(ni)] = 1.0 - std::exp(-cfg.alpha * Z);
      }
    }
    // argmin_i β_i P_i, first index on ties.
    std::vector<const float*> pi(M);
    for (int i = 0; i < M; ++i) pi[i] = Pi[i].data<float>();
    int32_t* winner = r.winner.data();
#pragma omp parallel for schedule(static)
    for (int64_t p = 0; p < P; ++p) {
      const double* beta = r.beta.data() + size_t(p / HW) * M;
      int best = 0;
      float best_e = float(beta[0] * pi[0][p]);
      for (int i = 1; i < M; ++i) {
        const float e = float(beta[i] * pi[i][p]);
        if (e < best_e) {
          best_e = e;
          best = i;
        }
      }
      winner[p] = best;
      db[p] = di[best][p];
      eb[p] = best_e;
    }
    for (int64_t p = 0; p < P; ++p) ++r.wins[size_t(winner[p])];
  } else if (cfg.method == EnsembleMethod::Random) {
    pick_all(int(Rng(seed, stream_id("ensemble-random")).below(random_key, uint64_t(M))));
  } else if (cfg.method == EnsembleMethod::Single) {
    if (cfg.single_teacher < 0 || cfg.single_teacher >= M)
      throw std::invalid_argument("--ensemble_teacher " + std::to_string(cfg.single_teacher) + " out of range for " +
                                  std::to_string(M) + " teachers");
    pick_all(cfg.single_teacher);
  } else {  // Mean or Median
    const bool mean = cfg.method == EnsembleMethod::Mean;
#pragma omp parallel
    {
      std::vector<float> vals(M);
#pragma omp for schedule(static)
      for (int64_t p = 0; p < P; ++p) {
        for (int i = 0; i < M; ++i) vals[i] = di[i][p];
        if (mean) {
          double s = 0;
          for (float v : vals) s += v;
          db[p] = float(s / M);
        } else {  // lower median, as torch.median
          std::nth_element(vals.begin(), vals.begin() + (M - 1) / 2, vals.end());
          db[p] = vals[(M - 1) / 2];
        }
      }
    }
  }

  // Sparse overwrite, monitor and unsupervised weight.
  const float* z = sparse.data<float>();
  const float* v = validity.data<float>();
  float* q = r.monitor.data<float>();
  float* u = r.unsup_weight.data<float>();
  const bool monitored = selects && cfg.lambda > 0;
  const bool overwrite = cfg.overwrite_delta > 0 && (selects || cfg.overwrite_all_methods);
  const double delta = cfg.overwrite_delta, cap = cfg.max_target_depth;
  const float lambda = float(cfg.lambda);
  int64_t n_capped = 0;
#pragma omp parallel for schedule(static) reduction(+ : n_capped)
  for (int64_t p = 0; p < P; ++p) {
    if (overwrite && v[p] > 0 && std::abs(db[p] - z[p]) < delta) db[p] = z[p];
    if (cap > 0 && db[p] > cap) {
      db[p] = 0;
      ++n_capped;
    }
    const float ind = db[p] > 0 ? 1.0f : 0.0f;
    q[p] = monitored ? ind * std::exp(-lambda * eb[p]) : ind;
    u[p] = monitored ? 1.0f - q[p] : 1.0f;
  }
  r.n_capped = n_capped;
  return r;
}

}  // namespace mondi::train
