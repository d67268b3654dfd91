#!/usr/bin/env python3
"""Projected data-parallel scaling of `mpirun -np P mondi train` (one rank of c threads per node).

A model, not a measurement: it takes the step time measured on this machine and the size of what a
step reduces, and states the formula (docs/distributed.md):

  t_sample(c)  = step_seconds / measured_batch * measured_cores / c        (compute scales with cores)
  T_compute    = (B / P) * t_sample(c)                                       (B = global batch, P nodes)
  T_comm       = 2 * ceil(log2 P) * (V / beta + n_coll * alpha)              (tree reduce + broadcast)
  T_step       = T_compute + T_comm                                          (no overlap)
  efficiency   = T_compute / T_step
  days         = epochs * ceil(N_train / B) * T_step / 86400

V is the bytes a step sums over samples (student gradient once, pose-network weight gradients once
per pose call), n_coll the number of tree sums per step, alpha the per-message latency, beta the
link bandwidth. P > B is impossible (a rank needs a sample), so rows with more nodes than 8 use
B = P, which is not the reference recipe.
"""
import argparse
import math


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--step_seconds", type=float, required=True, help="measured batch step (s) on this machine")
    ap.add_argument("--measured_batch", type=int, default=8)
    ap.add_argument("--measured_cores", type=int, default=2)
    ap.add_argument("--reduced_mb", type=float, default=53.2,
                    help="MB summed over samples per step (student 21.3 + pose 2 x 15.9)")
    ap.add_argument("--collectives", type=int, default=164, help="tree sums per step")
    ap.add_argument("--latency_us", type=float, default=50.0)
    ap.add_argument("--bandwidths_gbit", type=float, nargs="+", default=[10, 25])
    ap.add_argument("--nodes", type=int, nargs="+", default=[8, 16, 32, 64, 128])
    ap.add_argument("--cores", type=int, nargs="+", default=[2, 16])
    a = ap.parse_args()
    if a.step_seconds <= 0 or a.measured_batch < 1 or a.measured_cores < 1:
        ap.error("--step_seconds, --measured_batch and --measured_cores must be positive")

    runs = {"VOID (45,000 frames, 50 epochs)": (45000, 50), "KITTI (85,898 frames, 200 epochs)": (85898, 200)}
    print("| nodes | cores/node | link | batch | compute s | comm s | step s | efficiency | VOID days | KITTI days |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for gbit in a.bandwidths_gbit:
        beta = gbit * 1e9 / 8
        for c in a.cores:
            t_sample = a.step_seconds / a.measured_batch * a.measured_cores / c
            for P in a.nodes:
                B = max(8, P)
                compute = B / P * t_sample
                comm = 2 * math.ceil(math.log2(P)) * (a.reduced_mb * 1e6 / beta + a.collectives * a.latency_us * 1e-6)
                step = compute + comm
                days = [e * math.ceil(n / B) * step / 86400 for n, e in runs.values()]
                print(f"| {P} | {c} | {gbit:g} Gbit/s | {B} | {compute:.3f} | {comm:.3f} | {step:.3f} | "
                      f"{100 * compute / step:.0f}% | {days[0]:.1f} | {days[1]:.1f} |")
    one = a.step_seconds * math.ceil(45000 / a.measured_batch) * 50 / 86400
    print(f"\nOne {a.measured_cores}-core process, batch {a.measured_batch}: VOID 50 epochs = {one:.1f} days.")


if __name__ == "__main__":
    main()
