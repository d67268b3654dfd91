// Time per frame of each classical teacher on a 480×640 piecewise-planar scene with 1500 uniformly
// sampled points (~0.5 %, VOID density). Run with --benchmark_repetitions=3 on a quiet machine.
#include <benchmark/benchmark.h>

#include <cmath>

#include "model/teachers/teacher.h"
#include "train/eval/simulate_sparse.h"

namespace {

struct Frame {
  mondi::Tensor depth, image, sparse;
};

const Frame& frame() {
  static Frame f = [] {
    const int H = 480, W = 640;
    Frame r{mondi::Tensor::zeros({H, W}), mondi::Tensor::zeros({H, W, 3}), {}};
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const bool box = y > 120 && y < 300 && x > 200 && x < 420;
        r.depth.data<float>()[y * W + x] = box ? 1.5f : float(3.0 + 0.002 * x + 0.003 * y);
        for (int c = 0; c < 3; ++c)
          r.image.data<float>()[(y * W + x) * 3 + c] = float((box ? 180 : 70) + 20 * (((x / 8) + (y / 8)) % 2) + 10 * c);
      }
    r.sparse = mondi::eval::simulate_uniform_sparse(r.depth, 1500, 1);
    return r;
  }();
  return f;
}

void BM_teacher(benchmark::State& state, const char* name) {
  const auto& t = mondi::teachers::find_teacher(name);
  const Frame& f = frame();
  for (auto _ : state) benchmark::DoNotOptimize(t.run(f.sparse, f.image, mondi::Tensor()));
  state.SetLabel("480x640, 1500 points");
}

BENCHMARK_CAPTURE(BM_teacher, nearest, "nearest")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_teacher, ip_basic, "ip_basic")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_teacher, ip_basic_vio, "ip_basic_vio")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_teacher, geodesic, "geodesic")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_teacher, harmonic, "harmonic")->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
