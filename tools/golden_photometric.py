#!/usr/bin/python3
"""PyTorch oracle for the photometric kernels (docs/reference-behaviour.md §Photometric) and the S2D pooling semantics (§S2D).

Writes small NHWC .npy fixtures into tests/fixtures/photometric/ (run from the repository root), at the
shapes and windows of the kPhotometricGolden / kPoolGolden rows of tests/cases/:
  ssim_x, ssim_y       [2,9,11,3] float64 images in [0,1]
  ssim_s               [2,9,11,1] structural residual Σ_ch clamp((1 − SSIM)/2, 0, 1)
  ssim_r               [2,9,11,1] random projection; ssim_dx, ssim_dy = ∂(Σ r·s)/∂x, ∂/∂y
  pool_z               [1,40,45,1] float32 sparse depth (≈12 % non-zero, quantised to 0.5 m: many ties)
  pool_{min,max}{5,15,29}     pooled maps
  pool_r               random projection; pool_{min,max}{k}_dz = ∂(Σ r·pool)/∂z (routing of ties)
The SSIM term is written exactly as docs/reference-behaviour.md §Photometric describes the reference: ReflectionPad2d(1), AvgPool2d(3, 1),
the μ/σ formulas, clamp, sum over channels. The min pool is the reference's −999 trick with max_pool2d.
"""
import os

import numpy as np
import torch

from case_list import int_array, rows

OUT = os.path.join("tests", "fixtures", "photometric")
# Shapes and windows from the case lists (tests/cases/photometric_cases.h, pool_cases.h).
(SSIM,) = rows("photometric_cases.h", "kPhotometricCases", ("N", "H", "W", "C"), "kPhotometricGolden")
(POOL,) = rows("pool_cases.h", "kPoolCases", ("N", "H", "W", "C"), "kPoolGolden")
POOL_WINDOWS = int_array("pool_cases.h", "kPoolGoldenWindows")


def nhwc(t):
    return t.detach().permute(0, 2, 3, 1).contiguous().numpy()


def structural_residual(x, y):
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    pad = torch.nn.ReflectionPad2d(1)
    pool = torch.nn.AvgPool2d(3, 1)
    x, y = pad(x), pad(y)
    mu_x, mu_y = pool(x), pool(y)
    sigma_x = pool(x ** 2) - mu_x ** 2
    sigma_y = pool(y ** 2) - mu_y ** 2
    sigma_xy = pool(x * y) - mu_x * mu_y
    numer = (2 * mu_x * mu_y + c1) * (2 * sigma_xy + c2)
    denom = (mu_x ** 2 + mu_y ** 2 + c1) * (sigma_x + sigma_y + c2)
    score = torch.clamp((1.0 - numer / denom) / 2.0, 0.0, 1.0)
    return torch.sum(score, dim=1, keepdim=True)


def min_pool(z, k):
    flagged = torch.where(z == 0, -999.0 * torch.ones_like(z), -z)
    p = -torch.nn.functional.max_pool2d(flagged, kernel_size=k, stride=1, padding=k // 2)
    return torch.where(p == 999, torch.zeros_like(p), p)


def max_pool(z, k):
    return torch.nn.functional.max_pool2d(z, kernel_size=k, stride=1, padding=k // 2)


def main():
    os.makedirs(OUT, exist_ok=True)
    g = torch.Generator().manual_seed(20261214)

    def save(name, a):
        np.save(os.path.join(OUT, name + ".npy"), a)

    # SSIM: x, y correlated so the scores spread over (0, 1).
    shape = (SSIM["N"], SSIM["C"], SSIM["H"], SSIM["W"])
    x = torch.rand(*shape, generator=g, dtype=torch.float64)
    y = (0.6 * x + 0.4 * torch.rand(*shape, generator=g, dtype=torch.float64)).clamp(0, 1)
    x.requires_grad_(True)
    y.requires_grad_(True)
    s = structural_residual(x, y)
    r = torch.rand(s.shape, generator=g, dtype=torch.float64) * 2 - 1
    (s * r).sum().backward()
    for name, t in [("ssim_x", x), ("ssim_y", y), ("ssim_s", s), ("ssim_r", r), ("ssim_dx", x.grad), ("ssim_dy", y.grad)]:
        save(name, nhwc(t))

    # Pools on a sparse, quantised depth map.
    pshape = (POOL["N"], POOL["C"], POOL["H"], POOL["W"])
    keep = torch.rand(*pshape, generator=g) < 0.12
    depth = torch.round(torch.rand(*pshape, generator=g) * 15 + 1) * 0.5
    z = torch.where(keep, depth, torch.zeros_like(depth)).float()
    save("pool_z", nhwc(z))
    r = (torch.rand(*pshape, generator=g) * 2 - 1).float()
    save("pool_r", nhwc(r))
    for k in POOL_WINDOWS:
        for kind, fn in (("min", min_pool), ("max", max_pool)):
            zz = z.clone().requires_grad_(True)
            p = fn(zz, k)
            (p * r).sum().backward()
            save("pool_%s%d" % (kind, k), nhwc(p))
            save("pool_%s%d_dz" % (kind, k), nhwc(zz.grad))
    print("wrote fixtures to", OUT, "torch", torch.__version__)


if __name__ == "__main__":
    main()
