#!/usr/bin/python3
"""PyTorch timing to put next to bench_ensemble: teacher selection of a batch-8 step at 448x576 with seven
teachers and two temporal views, written with the operations the released code uses (no gradient):
per teacher and view, backprojection with K^-1, K T, division by z + 1e-7, grid_sample (border,
align_corners=True), the structural residual (ReflectionPad2d(1) + AvgPool2d(3, 1), sum over channels of
clamp((1 - SSIM)/2)); the minimum over views; beta from the 3x3 min-dilated sparse depth; the argmin over
teachers, the gather of the distilled depth, the 0.3 m sparse overwrite and Q = 1[d > 0] exp(-lambda E).
The scene is the one bench_ensemble builds (a textured image, teachers scattered around a smooth depth).
Prints wall-clock and process-CPU ms per sample (the batch's time / 8), min and median over --reps runs
after 2 warm-ups.
  run: /usr/bin/python3 bench/torch_ensemble.py --reps 5
"""
import argparse
import os
import sys

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
from golden_photometric import min_pool, structural_residual  # noqa: E402
from torch_reproject import reproject  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from torch_photometric import timed  # noqa: E402

N, H, W, M = 8, 448, 576, 7
FOCAL, CX, CY = 520.0, 287.5, 223.5


def scene():
    g = torch.Generator().manual_seed(1)
    v, u = torch.meshgrid(torch.arange(H, dtype=torch.float32), torch.arange(W, dtype=torch.float32), indexing="ij")
    depth = 2.0 + 1.5 * torch.sin(0.011 * u) * torch.cos(0.007 * v) + 0.002 * v

    def image(shift):
        x = u + shift
        return torch.stack([0.5 + 0.2 * torch.sin(0.09 * x + c) * torch.cos(0.05 * v) + 0.1 * torch.sin(0.31 * x - 0.23 * v)
                            for c in range(3)], 0).expand(N, 3, H, W).contiguous()

    img, prev, nxt = image(0.0), image(3.0), image(-3.0)
    teachers = [(depth * (0.85 + 0.3 * torch.rand(N, 1, H, W, generator=g))) for _ in range(M)]
    keep = torch.rand(N, 1, H, W, generator=g) < 0.005
    sparse = torch.where(keep, depth.expand(N, 1, H, W), torch.zeros(N, 1, H, W))
    K = torch.tensor([[FOCAL, 0, CX], [0, FOCAL, CY], [0, 0, 1]]).expand(N, 3, 3).contiguous()
    poses = []
    for tx in (0.04, -0.04):
        T = torch.eye(4).repeat(N, 1, 1)
        T[:, 0, 2], T[:, 2, 0], T[:, 0, 3] = 0.01 * tx, -0.01 * tx, -tx
        poses.append(T)
    return img, [prev, nxt], teachers, sparse, K, poses


def warp(image, depth, K, T):
    n, _, h, w = depth.shape
    pix = reproject(depth, K, T)
    gx = 2.0 * pix[:, 0, :] / (w - 1) - 1.0
    gy = 2.0 * pix[:, 1, :] / (h - 1) - 1.0
    grid = torch.stack([gx, gy], -1).reshape(n, h, w, 2)
    return F.grid_sample(image, grid, mode="bilinear", padding_mode="border", align_corners=True)


def select(img, views, teachers, sparse, K, poses, alpha=1.0, lam=0.1, delta=0.3):
    residuals = []
    for d in teachers:
        r = None
        for src, T in zip(views, poses):
            s = structural_residual(warp(src, d, K, T), img)
            r = s if r is None else torch.min(r, s)
        residuals.append(r)
    zdil = min_pool(sparse, 3)
    valid = zdil > 0
    E = []
    for d, r in zip(teachers, residuals):
        e = torch.where(valid, torch.abs(d - zdil) / torch.where(valid, zdil, torch.ones_like(zdil)), torch.zeros_like(d))
        Z = e.mean(dim=(1, 2, 3), keepdim=True)
        E.append((1 - torch.exp(-alpha * Z)) * r)
    E = torch.cat(E, 1)
    err, idx = torch.min(E, dim=1, keepdim=True)
    dbar = torch.gather(torch.cat(teachers, 1), 1, idx)
    close = (sparse > 0) & (torch.abs(dbar - sparse) < delta)
    dbar = torch.where(close, sparse, dbar)
    q = (dbar > 0).float() * torch.exp(-lam * err)
    return dbar, q


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    if args.reps < 1 or args.threads < 1:
        ap.error("--reps and --threads must be positive")
    torch.set_num_threads(args.threads)
    img, views, teachers, sparse, K, poses = scene()
    with torch.no_grad():
        tmin, tmed, cmed = (t / N for t in timed(lambda: select(img, views, teachers, sparse, K, poses), args.reps))
    print("torch %s, %d threads, %d reps, batch %d (times per sample)" % (torch.__version__, torch.get_num_threads(),
                                                                          args.reps, N))
    print("%-44s wall min %8.1f ms  median %8.1f ms   process CPU median %8.1f ms"
          % ("select_teachers (7 teachers x 2 views)", tmin, tmed, cmed))


if __name__ == "__main__":
    main()
