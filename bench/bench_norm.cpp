// batch_norm_train at PoseNet's shapes of a batch-8 step at 448×576 (its first three layers: 224×288×16,
// 112×144×32, 56×72×64), inside a SampleScope of the whole batch as the trainer runs it, forward alone
// and forward + backward. "GB/s" counts the minimal traffic: forward reads x twice for the statistics and
// once more to write y and x̂; backward reads dy and x̂ for the sums, then dy, x̂ and dx and writes dx.
// "of_triad" is that rate over the STREAM triad of bench_common.h.
//   run: build/bench/bench_norm --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "bench/bench_common.h"
#include "engine/autograd.h"
#include "engine/ops.h"
#include "engine/process_group.h"
#include "engine/rng.h"
#include "engine/sample_scope.h"

using namespace mondi;

namespace {

constexpr int64_t N = 8;

Tensor uniform(const Shape& s, uint64_t seed) {
  Tensor t = Tensor::empty(s);
  const Rng rng(seed, stream_id("bench-norm"));
  for (int64_t i = 0; i < t.numel(); ++i) t.data<float>()[i] = float(rng.uniform(uint64_t(i), -1, 1));
  return t;
}

void BM_batch_norm(benchmark::State& state) {
  const int64_t H = state.range(0), W = state.range(1), C = state.range(2);
  const bool with_backward = state.range(3) != 0;
  const Tensor x0 = uniform({N, H, W, C}, 1), dy = uniform({N, H, W, C}, 2);
  Var x(x0, true), gamma(Tensor::full({C}, 1.0), true), beta(Tensor::zeros({C}), true);
  for (auto _ : state) {
    Var y;
    {
      const SampleScope scope(SampleBatch{&ProcessGroup::world(), N, {0, N}});
      y = batch_norm_train(x, gamma, beta, Tensor(), Tensor());
    }
    if (with_backward) backward(y, dy);
    (void)take_tape();
    benchmark::DoNotOptimize(y.value().data<float>());
  }
  const double bytes = 4.0 * double(x0.numel()) * (with_backward ? 4 + 6 : 4);
  state.counters["GB/s"] = benchmark::Counter(bytes * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["of_triad"] =
      benchmark::Counter(bytes / mondi::bench::triad_bytes_per_second(), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_batch_norm)
    ->ArgNames({"H", "W", "C", "bwd"})
    ->Args({224, 288, 16, 0})
    ->Args({224, 288, 16, 1})
    ->Args({112, 144, 32, 1})
    ->Args({56, 72, 64, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
