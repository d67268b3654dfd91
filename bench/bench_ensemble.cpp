// Teacher selection as the trainer calls it: one sample of a batch-8 step at the reference crop
// (448×576), seven teachers, the two temporal views. select_teachers computes, per teacher and view, a
// reprojection, a bilinear warp and an SSIM residual (14 of each), then combines the views, computes β,
// takes the per-pixel argmin and the monitor. BM_view_residual times one of the 14 residuals alone, so
// 14 × its time over BM_select_teachers/mondi is the residuals' share; the rest is the combining code.
// BM_select_teachers/mean (no views) is the combining code of a baseline. "Time" is wall clock per call
// (one sample); "CPU" is the process CPU time of all threads.
//   run: build/bench/bench_ensemble --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "engine/rng.h"
#include "train/ensemble.h"

using namespace mondi;
using namespace mondi::train;

namespace {

constexpr int H = 448, W = 576, M = 7;
constexpr double F = 520, CX = 287.5, CY = 223.5;

// A textured image of a smooth scene, teachers that scatter around the scene's depth, sparse points on
// 0.5 % of the pixels, and small camera motions: the workload of a real step, not of random noise.
struct Scene {
  Tensor image = Tensor::empty({1, H, W, 3}), prev = Tensor::empty({1, H, W, 3}), next = Tensor::empty({1, H, W, 3});
  Tensor K = Tensor::from({1, 3, 3}, std::vector<float>{float(F), 0, float(CX), 0, float(F), float(CY), 0, 0, 1});
  Tensor sparse = Tensor::zeros({1, H, W, 1}), validity = Tensor::zeros({1, H, W, 1});
  std::vector<Tensor> teachers;
  std::vector<EnsembleView> views;

  static double depth_at(int v, int u) { return 2.0 + 1.5 * std::sin(0.011 * u) * std::cos(0.007 * v) + 0.002 * v; }

  Scene() {
    const Rng rng(1, stream_id("bench-ensemble"));
    Tensor* imgs[3] = {&image, &prev, &next};
    for (int k = 0; k < 3; ++k)
      for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u)
          for (int c = 0; c < 3; ++c) {
            const double x = u + 3.0 * (k == 1) - 3.0 * (k == 2);
            imgs[k]->data<float>()[(int64_t(v) * W + u) * 3 + c] =
                float(0.5 + 0.2 * std::sin(0.09 * x + c) * std::cos(0.05 * v) + 0.1 * std::sin(0.31 * x - 0.23 * v));
          }
    for (int i = 0; i < M; ++i) {
      Tensor t = Tensor::empty({1, H, W, 1});
      for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u) {
          const uint64_t idx = (uint64_t(i) * H + v) * W + u;
          t.data<float>()[int64_t(v) * W + u] = float(depth_at(v, u) * rng.uniform(idx, 0.85, 1.15));
        }
      teachers.push_back(t);
    }
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u)
        if (rng.uniform(uint64_t(M) * H * W + uint64_t(v) * W + u) < 0.005) {
          sparse.data<float>()[int64_t(v) * W + u] = float(depth_at(v, u));
          validity.data<float>()[int64_t(v) * W + u] = 1;
        }
    for (double tx : {0.04, -0.04}) {
      EnsembleView view;
      view.image = tx > 0 ? prev : next;
      view.pose = Tensor::zeros({1, 4, 4});
      float* p = view.pose.data<float>();
      p[0] = p[5] = p[10] = p[15] = 1;
      p[2] = float(0.01 * tx), p[8] = float(-0.01 * tx);  // a small yaw
      p[3] = float(-tx);
      views.push_back(view);
    }
  }
};

Scene& scene() {
  static Scene s;
  return s;
}

void BM_select_teachers(benchmark::State& state) {
  Scene& s = scene();
  EnsembleConfig cfg;
  cfg.method = state.range(0) ? EnsembleMethod::MonDi : EnsembleMethod::Mean;
  const std::vector<EnsembleView> none;
  for (auto _ : state) {
    EnsembleResult r = select_teachers(cfg, s.image, s.teachers, state.range(0) ? s.views : none, s.K, s.sparse,
                                       s.validity, 1, 0);
    benchmark::DoNotOptimize(r.distilled.data<float>());
  }
  state.SetLabel(state.range(0) ? "mondi, 7 teachers x 2 views" : "mean, 7 teachers");
}
BENCHMARK(BM_select_teachers)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();

void BM_view_residual(benchmark::State& state) {
  Scene& s = scene();
  for (auto _ : state) {
    Tensor r = view_residual(s.image, s.teachers[0], s.views[0], s.K, kernels::SsimScore::ReferenceClampedSum);
    benchmark::DoNotOptimize(r.data<float>());
  }
}
BENCHMARK(BM_view_residual)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
