// Geometry kernel benchmarks at the training shape 8×3×448×576 (VOID crop, batch 8).
// Each benchmark reports wall-clock rates: "Mpix/s" (output pixels), "GB/s" (bytes moved / time, the
// minimal traffic listed per kernel below, counting read-modify-write outputs twice) and "of_triad"
// (GB/s as a fraction of the STREAM-triad bandwidth measured by BM_stream_triad in this same program,
// a[i] = b[i] + s·c[i] on 3×64 MiB with all threads, best of 10, 12 bytes per element).
// "cpu_ms" is the CPU time of all threads per call: on a time-shared machine it is the robust cost
// measure (run with OMP_WAIT_POLICY=passive so idle OpenMP threads do not spin).
// Coordinates mimic a warp: identity + up to ±4 px of smooth motion, ~3% of samples outside the image.
//   run: build-geometry/bench/bench_geometry --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <vector>

#include "bench/bench_common.h"
#include "tests/cases/geometry_cases.h"
#include "engine/rng.h"
#include "kernels/backproject.h"
#include "kernels/grid_sample.h"
#include "kernels/reproject.h"

using namespace mondi;
using namespace mondi::kernels;

namespace {

// The kGridBench case of tests/cases/geometry_cases.h (warping an image onto its own grid).
constexpr cases::GridSampleCase kCase = cases::first_with(cases::kGridSampleCases, cases::kGridBench);
static_assert(kCase.N > 0 && kCase.Ho == kCase.H && kCase.Wo == kCase.W, "one same-size bench case");
constexpr int N = kCase.N, H = kCase.H, W = kCase.W, C = kCase.C;
constexpr int64_t P = int64_t(N) * H * W;

std::vector<float> uniform(int64_t n, uint64_t seed, float lo, float hi) {
  std::vector<float> v(n);
  Rng rng(seed, stream_id("bench-geometry"));
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < n; ++i) v[i] = float(rng.uniform(uint64_t(i), lo, hi));
  return v;
}

struct Data {
  std::vector<float> image = uniform(P * C, 1, 0, 1), dout = uniform(P * C, 2, -1, 1);
  std::vector<float> coords = std::vector<float>(P * 2), dcoords = uniform(P * 2, 3, -1, 1);
  std::vector<float> depth = uniform(P, 4, 0.5f, 10), K = std::vector<float>(9 * N), pose = std::vector<float>(16 * N);
  std::vector<float> out = std::vector<float>(P * C), dimage = std::vector<float>(P * C), grad_xy = std::vector<float>(P * 2);
  std::vector<float> xyz = std::vector<float>(P * 3), ddepth = std::vector<float>(P), dpose = std::vector<float>(16 * N);
  Data() {
    auto jitter = uniform(P * 2, 5, -0.3f, 0.3f);
#pragma omp parallel for schedule(static)
    for (int64_t p = 0; p < P; ++p) {
      const int n = int(p / (H * W)), v = int(p / W % H), u = int(p % W);
      coords[2 * p] = float(u + 4.0 * std::sin(0.01 * v + n) + 2.0 * std::cos(0.013 * u) + jitter[2 * p]);
      coords[2 * p + 1] = float(v + 3.0 * std::cos(0.011 * u + n) + 1.5 * std::sin(0.017 * v) + jitter[2 * p + 1]);
    }
    for (int n = 0; n < N; ++n) {
      const float k[9] = {0.9f * W, 0, 0.5f * W, 0, 0.9f * W, 0.5f * H, 0, 0, 1};
      std::copy(k, k + 9, K.begin() + 9 * n);
    }
    std::vector<float> v6(6 * N);
    for (int n = 0; n < N; ++n) {
      const float r[6] = {0.01f, -0.02f, 0.005f * n, 0.05f, -0.02f, 0.1f};
      std::copy(r, r + 6, v6.begin() + 6 * n);
    }
    pose_from_axis_angle(N, v6.data(), pose.data());
  }
};

Data& data() {
  static Data d;
  return d;
}

using mondi::bench::triad_bytes_per_second;

using mondi::bench::process_cpu_seconds;

// Runs `body` per iteration; sets the rate counters from the measured wall time.
template <class F> void run(benchmark::State& state, double pixels, double bytes, F body) {
  const double triad = triad_bytes_per_second();
  double secs = 0, cpu = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = process_cpu_seconds();
    body();
    cpu += process_cpu_seconds() - c0;
    secs += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  const double it = double(state.iterations());
  state.counters["cpu_ms"] = 1e3 * cpu / it;  // CPU time of all threads per call (robust to time-sharing)
  state.counters["Mpix/s"] = pixels * it / secs / 1e6;
  state.counters["GB/s"] = bytes * it / secs / 1e9;
  state.counters["of_triad"] = bytes * it / secs / triad;
}

void BM_stream_triad(benchmark::State& state) {
  const int64_t n = int64_t(1) << 24;
  std::vector<float> a(n), b(n, 1.0f), c(n, 2.0f);
  run(state, double(n), 12.0 * double(n), [&] {
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < n; ++i) a[i] = b[i] + 0.5f * c[i];
    benchmark::DoNotOptimize(a.data());
  });
  state.counters["best_GB/s"] = triad_bytes_per_second() / 1e9;
}

const SampleGeom kGeom{N, H, W, C, H, W, Padding::Border};

// forward: image + coords + out
void BM_grid_sample_fwd(benchmark::State& state) {
  Data& d = data();
  run(state, double(P), 4.0 * P * (C + 2 + C),
      [&] { grid_sample(kGeom, d.image.data(), d.coords.data(), d.out.data()); });
}

// forward + backward (both gradients): forward traffic + image + coords + dout + dimage (rmw) + dcoords (rmw)
void BM_grid_sample_fwd_bwd(benchmark::State& state) {
  Data& d = data();
  run(state, double(P), 4.0 * P * ((C + 2 + C) + (C + 2 + C + 2 * C + 2 * 2)), [&] {
    grid_sample(kGeom, d.image.data(), d.coords.data(), d.out.data());
    std::fill(d.dimage.begin(), d.dimage.end(), 0.0f);
    std::fill(d.grad_xy.begin(), d.grad_xy.end(), 0.0f);
    grid_sample_backward(kGeom, d.image.data(), d.coords.data(), d.dout.data(), d.dimage.data(), d.grad_xy.data());
  });
}

// backward split: image gradient only (coords + dout + dimage rmw), coordinate gradient only
void BM_grid_sample_bwd_image(benchmark::State& state) {
  Data& d = data();
  run(state, double(P), 4.0 * P * (2 + C + 2 * C), [&] {
    grid_sample_backward(kGeom, d.image.data(), d.coords.data(), d.dout.data(), d.dimage.data(), nullptr);
  });
}
void BM_grid_sample_bwd_coords(benchmark::State& state) {
  Data& d = data();
  run(state, double(P), 4.0 * P * (C + 2 + C + 2 * 2), [&] {
    grid_sample_backward(kGeom, d.image.data(), d.coords.data(), d.dout.data(), nullptr, d.grad_xy.data());
  });
}

// plain reference loops (single-threaded), for the fast/reference ratio
void BM_grid_sample_fwd_ref(benchmark::State& state) {
  Data& d = data();
  run(state, double(P), 4.0 * P * (C + 2 + C),
      [&] { grid_sample_ref(kGeom, d.image.data(), d.coords.data(), d.out.data()); });
}
void BM_grid_sample_fwd_bwd_ref(benchmark::State& state) {
  Data& d = data();
  run(state, double(P), 4.0 * P * ((C + 2 + C) + (C + 2 + C + 2 * C + 2 * 2)), [&] {
    grid_sample_ref(kGeom, d.image.data(), d.coords.data(), d.out.data());
    std::fill(d.dimage.begin(), d.dimage.end(), 0.0f);
    std::fill(d.grad_xy.begin(), d.grad_xy.end(), 0.0f);
    grid_sample_backward_ref(kGeom, d.image.data(), d.coords.data(), d.dout.data(), d.dimage.data(), d.grad_xy.data());
  });
}

// reprojection forward: depth + coords
void BM_reproject_fwd(benchmark::State& state) {
  Data& d = data();
  run(state, double(P), 4.0 * P * (1 + 2),
      [&] { reproject(N, H, W, d.depth.data(), d.K.data(), d.pose.data(), d.grad_xy.data()); });
}
// reprojection backward to depth and pose: depth + dcoords + ddepth (rmw)
void BM_reproject_bwd(benchmark::State& state) {
  Data& d = data();
  run(state, double(P), 4.0 * P * (1 + 2 + 2), [&] {
    reproject_backward(N, H, W, d.depth.data(), d.K.data(), d.pose.data(), d.dcoords.data(), d.ddepth.data(),
                       d.dpose.data());
  });
}
void BM_reproject_fwd_ref(benchmark::State& state) {
  Data& d = data();
  run(state, double(P), 4.0 * P * (1 + 2),
      [&] { reproject_ref(N, H, W, d.depth.data(), d.K.data(), d.pose.data(), d.grad_xy.data()); });
}

// backprojection: z + xyz; backward dxyz + dz (rmw)
void BM_backproject_fwd(benchmark::State& state) {
  Data& d = data();
  run(state, double(P), 4.0 * P * (1 + 3), [&] { backproject(N, H, W, d.K.data(), d.depth.data(), d.xyz.data()); });
}
void BM_backproject_bwd(benchmark::State& state) {
  Data& d = data();
  run(state, double(P), 4.0 * P * (3 + 2),
      [&] { backproject_backward(N, H, W, d.K.data(), d.xyz.data(), d.ddepth.data()); });
}
void BM_stereo_fwd(benchmark::State& state) {
  Data& d = data();
  std::vector<float> fb(N, 50.0f);
  run(state, double(P), 4.0 * P * (1 + 2), [&] { stereo_coords(N, H, W, d.depth.data(), fb.data(), d.grad_xy.data()); });
}

}  // namespace

BENCHMARK(BM_stream_triad)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_grid_sample_fwd)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_grid_sample_fwd_bwd)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_grid_sample_bwd_image)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_grid_sample_bwd_coords)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_grid_sample_fwd_ref)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_grid_sample_fwd_bwd_ref)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_reproject_fwd)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_reproject_bwd)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_reproject_fwd_ref)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_backproject_fwd)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_backproject_bwd)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_stereo_fwd)->UseRealTime()->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
