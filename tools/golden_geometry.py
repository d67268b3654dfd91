#!/usr/bin/python3
"""Golden fixtures for the geometry kernels, computed with PyTorch in float64.

Writes tests/fixtures/geometry/*.npy (all arrays NHWC, float64):
  grid_<pad>_{image,coords,dout,out,dimage,dcoords}.npy  for pad in border, zeros
      torch.nn.functional.grid_sample(align_corners=True) on a 2x3x5x7 image at 2x4x6 pixel
      coordinates (the kGridGolden row of tests/cases/geometry_cases.h; the reprojection below uses its
      kPixelGolden grid), some outside the image and some exactly on its boundary; dcoords is the gradient
      w.r.t. pixel coordinates (torch's grid gradient times 2/(size-1)).
  reproj_{depth,K,pose6,dcoords,coords,ddepth,dpose6}.npy
      the reference's backproject -> K~ T -> divide by (z + 1e-7) with T from the axis-angle pose
      (Rodrigues as in docs/reference-behaviour.md §PoseNet), gradients of sum(dcoords * coords).
  chain_{image,dout,out,ddepth,dpose6}.npy
      grid_sample(border) of an image at those coordinates, gradients to depth and pose vector.
Usage: /usr/bin/python3 tools/golden_geometry.py [output_dir]
"""
import os
import sys

import numpy as np
import torch

import torch_reproject
from case_list import rows

torch.set_default_dtype(torch.float64)
OUT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "geometry")
os.makedirs(OUT, exist_ok=True)
gen = torch.Generator().manual_seed(1234)


def rand(*shape, lo=0.0, hi=1.0):
    return lo + (hi - lo) * torch.rand(*shape, generator=gen)


def save(name, t):
    np.save(os.path.join(OUT, name + ".npy"), t.detach().numpy().astype(np.float64))


def nchw_to_nhwc(t):
    return t.permute(0, 2, 3, 1).contiguous()


def to_grid(xy, H, W):
    """Pixel coordinates [N,Ho,Wo,2] -> align_corners=True normalised grid."""
    g = torch.empty_like(xy)
    g[..., 0] = 2.0 * xy[..., 0] / (W - 1) - 1.0
    g[..., 1] = 2.0 * xy[..., 1] / (H - 1) - 1.0
    return g


def away_from_grid_lines(x):
    f = x - torch.floor(x)
    return torch.where(f < 0.05, x + 0.1, torch.where(f > 0.95, x - 0.1, x))


# ---------------------------------------------------------------------------------------------
# grid sample
# Shapes from tests/cases/geometry_cases.h (the kGridGolden and kPixelGolden rows).
(_G,) = rows("geometry_cases.h", "kGridSampleCases", ("N", "H", "W", "C", "Ho", "Wo"), "kGridGolden")
N, C, H, W, Ho, Wo = _G["N"], _G["C"], _G["H"], _G["W"], _G["Ho"], _G["Wo"]
image = rand(N, C, H, W, lo=-1, hi=1)
xy = torch.stack([rand(N, Ho, Wo, lo=-2.0, hi=W + 1.0), rand(N, Ho, Wo, lo=-2.0, hi=H + 1.0)], dim=-1)
xy = away_from_grid_lines(xy)
# exact boundary points (they survive the pixel -> grid -> pixel round trip exactly)
xy[0, 0, 0] = torch.tensor([0.0, 1.5])
xy[0, 0, 1] = torch.tensor([W - 1.0, 2.25])
xy[0, 0, 2] = torch.tensor([3.5, 0.0])
xy[0, 0, 3] = torch.tensor([2.5, H - 1.0])
xy[1, 3, 5] = torch.tensor([0.0, 0.0])
dout = rand(N, C, Ho, Wo, lo=-1, hi=1)
for pad in ("border", "zeros"):
    img = image.clone().requires_grad_(True)
    grid = to_grid(xy, H, W).requires_grad_(True)
    out = torch.nn.functional.grid_sample(img, grid, mode="bilinear", padding_mode=pad, align_corners=True)
    (out * dout).sum().backward()
    dxy = grid.grad.clone()
    dxy[..., 0] *= 2.0 / (W - 1)
    dxy[..., 1] *= 2.0 / (H - 1)
    save(f"grid_{pad}_image", nchw_to_nhwc(image))
    save(f"grid_{pad}_coords", xy)
    save(f"grid_{pad}_dout", nchw_to_nhwc(dout))
    save(f"grid_{pad}_out", nchw_to_nhwc(out))
    save(f"grid_{pad}_dimage", nchw_to_nhwc(img.grad))
    save(f"grid_{pad}_dcoords", dxy)


# ---------------------------------------------------------------------------------------------
# rigid reprojection (docs/reference-behaviour.md §PoseNet, §Reconstruction)
def rodrigues(v):
    r, t = v[:, 0:3], v[:, 3:6]
    angle = torch.norm(r, 2, 1, True)
    a = r / (angle + 1e-7)
    c, s = torch.cos(angle)[:, 0], torch.sin(angle)[:, 0]
    x, y, z = a[:, 0], a[:, 1], a[:, 2]
    C1 = 1 - c
    R = torch.stack([
        torch.stack([x * x * C1 + c, x * y * C1 - z * s, z * x * C1 + y * s], -1),
        torch.stack([x * y * C1 + z * s, y * y * C1 + c, y * z * C1 - x * s], -1),
        torch.stack([z * x * C1 - y * s, y * z * C1 + x * s, z * z * C1 + c], -1)], 1)
    Rh = torch.cat([torch.cat([R, torch.zeros(v.shape[0], 3, 1)], 2),
                    torch.tensor([0.0, 0.0, 0.0, 1.0]).expand(v.shape[0], 1, 4)], 1)
    Th = torch.eye(4).repeat(v.shape[0], 1, 1)
    Th[:, 0:3, 3] = t
    return torch.matmul(Th, Rh)


def reproject(depth, K, T):
    n, _, h, w = depth.shape
    return torch_reproject.reproject(depth, K, T).reshape(n, 2, h, w).permute(0, 2, 3, 1)  # [N,H,W,2] pixels


(_P,) = rows("geometry_cases.h", "kPixelGridCases", ("N", "H", "W"), "kPixelGolden")
N, H, W = _P["N"], _P["H"], _P["W"]
depth = rand(N, 1, H, W, lo=1.0, hi=6.0)
K = torch.zeros(N, 3, 3)
K[:, 0, 0] = torch.tensor([7.0, 7.5])
K[:, 0, 1] = torch.tensor([0.0, 0.2])
K[:, 0, 2] = torch.tensor([3.6, 3.4])
K[:, 1, 1] = torch.tensor([6.5, 7.0])
K[:, 1, 2] = torch.tensor([2.4, 2.7])
K[:, 2, 2] = 1.0
pose6 = torch.tensor([[0.03, -0.05, 0.02, 0.2, -0.1, 0.15], [-0.04, 0.02, 0.06, -0.3, 0.05, 0.1]])
dcoords = rand(N, H, W, 2, lo=-1, hi=1)
d = depth.clone().requires_grad_(True)
p = pose6.clone().requires_grad_(True)
coords = reproject(d, K, rodrigues(p))
(coords * dcoords).sum().backward()
save("reproj_depth", nchw_to_nhwc(depth))
save("reproj_K", K)
save("reproj_pose6", pose6)
save("reproj_pose44", rodrigues(pose6))
save("reproj_dcoords", dcoords)
save("reproj_coords", coords)
save("reproj_ddepth", nchw_to_nhwc(d.grad))
save("reproj_dpose6", p.grad)

# full chain: warp an image with border padding
image = rand(N, 3, H, W)
dout = rand(N, 3, H, W, lo=-1, hi=1)
d = depth.clone().requires_grad_(True)
p = pose6.clone().requires_grad_(True)
xy = reproject(d, K, rodrigues(p))
out = torch.nn.functional.grid_sample(image, to_grid(xy, H, W), mode="bilinear", padding_mode="border",
                                      align_corners=True)
(out * dout).sum().backward()
save("chain_image", nchw_to_nhwc(image))
save("chain_dout", nchw_to_nhwc(dout))
save("chain_out", nchw_to_nhwc(out))
save("chain_ddepth", nchw_to_nhwc(d.grad))
save("chain_dpose6", p.grad)
print("wrote", OUT, "torch", torch.__version__)
