// The cost of summing a step's weight gradients over the samples of a batch, in the fixed tree
// (engine/sample_tree.h) that makes the result independent of the number of processes:
//   - fold:   one process adding its slice's per-sample gradients into the tree's nodes;
//   - finish: ProcessGroup::finish merging the nodes across processes and broadcasting the sum;
//   - pose:   the same, once per pose-network layer (its reductions happen inside backward);
//   - MPI_Allreduce(SUM) of the same buffer, for comparison (its association depends on the
//     number of processes, so it cannot give the same bits for 1, 2 and 4).
// Run it as `mpirun -np N build/bench/time_gradient_sum [--batch B] [--repeats R]`; one line per figure
// (median over the repeats, from rank 0).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#ifdef MONDI_WITH_MPI
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

#include "engine/process_group.h"
#include "engine/sample_tree.h"
#include "model/depth_net.h"
#include "model/posenet.h"

using namespace mondi;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  ProcessGroup::init(&argc, &argv);
  ProcessGroup& pg = ProcessGroup::world();
  int64_t batch = 8;
  int repeats = 7;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--batch" && i + 1 < argc) {
      batch = std::atoll(argv[++i]);
    } else if (a == "--repeats" && i + 1 < argc) {
      repeats = std::atoi(argv[++i]);
    } else {
      if (pg.rank() == 0)
        std::fprintf(stderr, "usage: [mpirun -np N] time_gradient_sum [--batch B] [--repeats R]\n");
      pg.finalize();
      return a == "--help" || a == "-h" ? 0 : 2;
    }
  }
  if (batch < pg.size() || repeats < 1) {
    if (pg.rank() == 0) std::fprintf(stderr, "time_gradient_sum: need --batch >= processes and --repeats >= 1\n");
    pg.finalize();
    return 2;
  }
  model::DepthNet student(model::DepthNetConfig::student());
  model::PoseNet pose;
  const int64_t n_student = student.params().numel(), n_pose = pose.params().numel(), n_all = n_student + n_pose;
  const SampleRange slice = rank_slice(batch, pg.size(), pg.rank());
  std::vector<float> grad(static_cast<std::size_t>(n_all), 1e-3f), out(static_cast<std::size_t>(n_all));
  std::vector<double> fold_s, finish_s, pose_s, allreduce_s;
  TreeSum<float> sum(batch, slice, n_all);  // reused, as the trainer does
  for (int r = 0; r < repeats; ++r) {
    pg.barrier();
    double t0 = now();
    sum.reset(batch, slice);
    for (int64_t s = slice.lo; s < slice.hi; ++s) sum.add(s, grad.data());
    const double t1 = now();
    pg.barrier();
    const double t2 = now();
    pg.finish(sum, out.data());
    const double t3 = now();
    fold_s.push_back(t1 - t0);
    finish_s.push_back(t3 - t2);
    // The pose network: per layer, the slice's partials side by side, folded in place and finished,
    // as its backward does.
    std::vector<float> parts;
    pg.barrier();
    const double t4 = now();
    for (const ParamInfo& p : pose.params().params()) {
      parts.assign(std::size_t(p.numel * slice.size()), 1e-3f);
      pg.finish(batch, fold_in_place(batch, slice, parts.data(), p.numel), p.numel, out.data());
    }
    pose_s.push_back(now() - t4);
#ifdef MONDI_WITH_MPI
    if (pg.distributed()) {
      pg.barrier();
      const double t5 = now();
      MPI_Allreduce(MPI_IN_PLACE, grad.data(), int(n_all), MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD);
      allreduce_s.push_back(now() - t5);
      std::fill(grad.begin(), grad.end(), 1e-3f);
    }
#endif
  }
  if (pg.rank() == 0) {
    std::printf("processes %d, batch %lld, gradient %lld floats (student %lld + pose %lld) = %.1f MB, %d repeats\n",
                pg.size(), (long long)batch, (long long)n_all, (long long)n_student, (long long)n_pose,
                double(n_all) * 4 / 1e6, repeats);
    std::printf("fold (rank 0, %lld samples)      %8.2f ms\n", (long long)slice.size(), 1e3 * median(fold_s));
    std::printf("finish (tree across processes)  %8.2f ms\n", 1e3 * median(finish_s));
    std::printf("pose per-layer tree sums (%zu)  %8.2f ms\n", pose.params().params().size(), 1e3 * median(pose_s));
    if (!allreduce_s.empty()) std::printf("MPI_Allreduce SUM (for scale)   %8.2f ms\n", 1e3 * median(allreduce_s));
  }
  pg.finalize();
  return 0;
}
