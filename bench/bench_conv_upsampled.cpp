// The decoder's "up" convolutions: a 3×3 conv of a 2× nearest upsampling, as one op by output phases
// (conv2d_upsampled) against the two ops it replaces (resize_nearest, then conv2d), forward alone and
// forward + backward (both gradients), one sample at the shapes of a 448×576 student crop.
// Counter "eff_GFLOPS" is the upsampled 3×3 conv's FLOPs (2 per multiply-add, 9 taps per output) per
// CPU-second of all threads, for both rows, so the two rows of a shape compare directly; their ratio is
// the speed-up. Run with OMP_NUM_THREADS=2 on a quiet machine.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "bench/bench_common.h"
#include "engine/gradcheck.h"
#include "engine/ops.h"

using namespace mondi;

namespace {

struct Shape4 {
  int h, w, Cin, Cout;  // input size and channels; the output is 2h × 2w
};
// deconv4 … deconv0 of the student decoder at a 448×576 crop.
const std::vector<Shape4> kShapes = {{14, 18, 512, 256}, {28, 36, 256, 128}, {56, 72, 128, 128},
                                     {112, 144, 128, 64}, {224, 288, 64, 12}};

void run(benchmark::State& st, Shape4 s, bool fused, bool with_backward) {
  const Tensor x0 = random_tensor({1, s.h, s.w, s.Cin}, 1, -1, 1, DType::F32);
  const Tensor w0 = random_tensor({3, 3, s.Cin, s.Cout}, 2, -0.1, 0.1, DType::F32);
  const Tensor g = random_tensor({1, 2 * s.h, 2 * s.w, s.Cout}, 3, -1, 1, DType::F32);
  const ConvActivation act = ConvActivation::leaky(0.2);
  const double c0 = bench::process_cpu_seconds();
  for (auto _ : st) {
    Var x(x0, with_backward), w(w0, with_backward);
    const Var y = fused ? conv2d_upsampled(x, w, act)
                        : conv2d(resize_nearest(x, 2 * s.h, 2 * s.w), w, Conv2dArgs{1, 1, 1, act});
    if (with_backward) backward(y, g);
    benchmark::DoNotOptimize(y.value().data<float>());
  }
  const double cpu = bench::process_cpu_seconds() - c0;
  const double macs = 4.0 * s.h * s.w * s.Cout * 9.0 * s.Cin;
  const double flops = 2.0 * macs * (with_backward ? 3 : 1) * double(st.iterations());
  st.counters["eff_GFLOPS"] = flops / cpu / 1e9;
}

}  // namespace

int main(int argc, char** argv) {
  for (const Shape4& s : kShapes) {
    const std::string shape = std::to_string(s.h) + "x" + std::to_string(s.w) + "_" + std::to_string(s.Cin) + "-" +
                              std::to_string(s.Cout);
    for (const bool bwd : {false, true})
      for (const bool fused : {false, true})
        benchmark::RegisterBenchmark(
            (std::string(bwd ? "fwd_bwd/" : "fwd/") + (fused ? "conv2d_upsampled/" : "resize_then_conv2d/") + shape)
                .c_str(),
            [s, fused, bwd](benchmark::State& st) { run(st, s, fused, bwd); })
            ->MeasureProcessCPUTime()
            ->Unit(benchmark::kMillisecond);
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
