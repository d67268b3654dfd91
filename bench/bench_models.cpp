// Inference time of the depth networks, batch 1, no gradient recording: student and KBNet at VOID
// (480x640) and KITTI (352x1216) resolution, synthetic weights, ~0.5 % (VOID) / ~5 % (KITTI) sparse
// points. Compare with `python3 bench/torch_models.py` (PyTorch, 2 threads, channels-last) run in the
// same session:  OMP_NUM_THREADS=2 ./bench_models --benchmark_repetitions=3
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include "engine/gradcheck.h"
#include "engine/ops.h"
#include "engine/rng.h"
#include "model/depth_net.h"
#include "model/synthetic_weights.h"

using namespace mondi;
using namespace mondi::model;

namespace {

double process_cpu_seconds() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return double(r.ru_utime.tv_sec + r.ru_stime.tv_sec) + 1e-6 * double(r.ru_utime.tv_usec + r.ru_stime.tv_usec);
}

void run(benchmark::State& st, bool student, bool kitti) {
  const int H = kitti ? 352 : 480, W = kitti ? 1216 : 640;
  const Dataset d = kitti ? Dataset::KITTI : Dataset::VOID;
  DepthNet net(student ? DepthNetConfig::student(d) : DepthNetConfig::kbnet(d));
  fill_synthetic_weights(net.params(), 0);
  Tensor image = random_tensor({1, H, W, 3}, 1, 0, 1, DType::F32);
  Tensor z = Tensor::zeros({1, H, W, 1}), v = Tensor::zeros({1, H, W, 1});
  Rng r(2, stream_id("bench-sparse"));
  const double p = kitti ? 0.05 : 0.005, far = kitti ? 80 : 6;
  for (int64_t i = 0; i < z.numel(); ++i)
    if (r.uniform(i) < p) z.data<float>()[i] = float(1 + (far - 1) * r.uniform(i + z.numel())), v.data<float>()[i] = 1;
  Tensor K = Tensor::from({1, 3, 3}, std::vector<float>{float(0.9 * W), 0, float(W / 2), 0, float(0.9 * W), float(H / 2), 0, 0, 1});
  {
    NoGrad ng;  // warm-up: the first forward fills the allocator's pools (page faults)
    net.forward(constant(image), constant(z), constant(v), K);
  }
  double cpu = 0;
  for (auto _ : st) {
    const double c0 = process_cpu_seconds();
    NoGrad ng;
    Var out = net.forward(constant(image), constant(z), constant(v), K);
    benchmark::DoNotOptimize(out.value().raw());
    cpu += process_cpu_seconds() - c0;
  }
  // CPU seconds of all threads per forward: on a loaded machine, wall time / 2 threads is misleading.
  st.counters["proc_cpu_s"] = cpu / double(st.iterations());
  st.SetLabel(std::string(student ? "student " : "kbnet ") + std::to_string(H) + "x" + std::to_string(W));
}

}  // namespace

BENCHMARK_CAPTURE(run, student_void_480x640, true, false)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2);
BENCHMARK_CAPTURE(run, kbnet_void_480x640, false, false)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2);
BENCHMARK_CAPTURE(run, student_kitti_352x1216, true, true)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2);
BENCHMARK_CAPTURE(run, kbnet_kitti_352x1216, false, true)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2);

BENCHMARK_MAIN();
