#!/usr/bin/python3
"""PyTorch CPU timings of the geometry kernels at 8x3x448x576, for side-by-side ratios with
bench/bench_geometry.cpp (same coordinate pattern: identity + smooth motion of a few pixels).

  grid_sample fwd        F.grid_sample(bilinear, border, align_corners=True)
  grid_sample fwd+bwd    forward + backward to image and grid
  reproject fwd / +bwd   the reference's backproject -> K~T -> divide by (z + 1e-7), pixel coords

Usage: OMP_WAIT_POLICY=passive /usr/bin/python3 bench/torch_geometry.py [threads=2] [repetitions=10];
prints the median and minimum wall time and the median CPU time (all threads) per op in ms.
"""
import math
import os
import sys
import time

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
import torch_reproject  # noqa: E402

threads = int(sys.argv[1]) if len(sys.argv) > 1 else 2
reps = int(sys.argv[2]) if len(sys.argv) > 2 else 10
torch.set_num_threads(threads)
N, C, H, W = 8, 3, 448, 576

g = torch.Generator().manual_seed(0)
image = torch.rand(N, C, H, W, generator=g)
dout = torch.rand(N, C, H, W, generator=g) * 2 - 1
v, u = torch.meshgrid(torch.arange(H, dtype=torch.float32), torch.arange(W, dtype=torch.float32), indexing="ij")
n = torch.arange(N, dtype=torch.float32).view(N, 1, 1)
x = u + 4.0 * torch.sin(0.01 * v + n) + 2.0 * torch.cos(0.013 * u) + (torch.rand(N, H, W, generator=g) - 0.5) * 0.6
y = v + 3.0 * torch.cos(0.011 * u + n) + 1.5 * torch.sin(0.017 * v) + (torch.rand(N, H, W, generator=g) - 0.5) * 0.6
grid = torch.stack([2 * x / (W - 1) - 1, 2 * y / (H - 1) - 1], -1).contiguous()
depth = 0.5 + 9.5 * torch.rand(N, 1, H, W, generator=g)
K = torch.tensor([[0.9 * W, 0, 0.5 * W], [0, 0.9 * W, 0.5 * H], [0, 0, 1.0]]).repeat(N, 1, 1)
T = torch.eye(4).repeat(N, 1, 1)
T[:, 0, 3] = 0.05
T[:, 2, 3] = 0.1


def timeit(fn):
    fn()
    ts, cs = [], []
    for _ in range(reps):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    ts.sort()
    cs.sort()
    return 1e3 * ts[len(ts) // 2], 1e3 * ts[0], 1e3 * cs[len(cs) // 2]


def gs_fwd():
    with torch.no_grad():
        F.grid_sample(image, grid, mode="bilinear", padding_mode="border", align_corners=True)


def gs_fwd_bwd():
    im = image.clone().requires_grad_(True)
    gr = grid.clone().requires_grad_(True)
    out = F.grid_sample(im, gr, mode="bilinear", padding_mode="border", align_corners=True)
    out.backward(dout)


def reproject(d):
    return torch_reproject.reproject(d, K, T)


def rp_fwd():
    with torch.no_grad():
        reproject(depth)


dco = torch.rand(N, 2, H * W, generator=g)


def rp_fwd_bwd():
    d = depth.clone().requires_grad_(True)
    reproject(d).backward(dco)


print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, {reps} repetitions: wall median / min ms,"
      " median CPU ms of all threads")
for name, fn in [("grid_sample_fwd", gs_fwd), ("grid_sample_fwd_bwd", gs_fwd_bwd), ("reproject_fwd", rp_fwd),
                 ("reproject_fwd_bwd", rp_fwd_bwd)]:
    med, best, cpu = timeit(fn)
    print(f"{name:24s} {med:9.2f} {best:9.2f} {cpu:9.2f}")
