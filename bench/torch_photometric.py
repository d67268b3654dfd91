#!/usr/bin/python3
"""PyTorch timings to put next to bench_photometric (same shapes, 2 threads, CPU, float32).

  SSIM term (ReflectionPad2d(1) + AvgPool2d(3,1) + clamp + channel sum, as in tools/golden_photometric.py)
  on 8×3×448×576, forward (graph recorded, both images require grad) and forward+backward (both grads);
  max_pool2d(k, stride 1, padding k//2) on 8×1×448×576 sparse depth for k = 15, 29, forward and
  forward+backward; the S2D min pool (−999 trick) for the same windows.
Prints min and median wall-clock ms and the median process CPU time (all threads) over --reps runs after
2 warm-ups.
  run: /usr/bin/python3 bench/torch_photometric.py --reps 10
"""
import argparse
import os
import statistics
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
from golden_photometric import max_pool, min_pool, structural_residual  # noqa: E402


def timed(fn, reps):
    for _ in range(2):
        fn()
    ts, cs = [], []
    for _ in range(reps):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
        cs.append((time.process_time() - c0) * 1e3)
    return min(ts), statistics.median(ts), statistics.median(cs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    g = torch.Generator().manual_seed(0)
    x = torch.rand(8, 3, 448, 576, generator=g)
    y = (0.7 * x + 0.3 * torch.rand(8, 3, 448, 576, generator=g))
    ds = torch.rand(8, 1, 448, 576, generator=g) * 2 - 1
    keep = torch.rand(8, 1, 448, 576, generator=g) < 0.05
    z = torch.where(keep, torch.rand(8, 1, 448, 576, generator=g) * 7.8 + 0.2, torch.zeros(8, 1, 448, 576))
    dz = torch.rand(8, 1, 448, 576, generator=g) * 2 - 1

    rows = []

    xa, ya = x.clone().requires_grad_(True), y.clone().requires_grad_(True)

    def ssim_fwd():
        return structural_residual(xa, ya)

    def ssim_fwd_bwd():
        xa.grad = None
        ya.grad = None
        structural_residual(xa, ya).backward(ds)

    rows.append(("ssim_forward", timed(ssim_fwd, args.reps)))
    rows.append(("ssim_forward_backward", timed(ssim_fwd_bwd, args.reps)))

    for k in (15, 29):
        za = z.clone().requires_grad_(True)

        def mp_fwd():
            return max_pool(z, k)

        def mp_fwd_bwd():
            za.grad = None
            max_pool(za, k).backward(dz)

        def minp_fwd():
            return min_pool(z, k)

        def minp_fwd_bwd():
            za.grad = None
            min_pool(za, k).backward(dz)

        rows.append(("max_pool%d_forward" % k, timed(mp_fwd, args.reps)))
        rows.append(("max_pool%d_forward_backward" % k, timed(mp_fwd_bwd, args.reps)))
        rows.append(("min_pool%d_forward (S2D -999 trick)" % k, timed(minp_fwd, args.reps)))
        rows.append(("min_pool%d_forward_backward" % k, timed(minp_fwd_bwd, args.reps)))

    print("torch %s, %d threads, %d reps" % (torch.__version__, torch.get_num_threads(), args.reps))
    for name, (tmin, tmed, cmed) in rows:
        print("%-40s wall min %8.1f ms  median %8.1f ms   process CPU median %8.1f ms" % (name, tmin, tmed, cmed))


if __name__ == "__main__":
    main()
