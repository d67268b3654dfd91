#!/usr/bin/python3
"""Dumps PyTorch golden tensors for the convolution kernels into tests/fixtures/conv/.

For each KBNet-like case: a fixed random input x, weight w and upstream gradient gy (float32 values),
then y = conv2d(x, w), gx = d(Σ gy·y)/dx and gw = d(Σ gy·y)/dw computed by PyTorch in float64 and
stored as float32. Layouts in the files are the engine's: activations NHWC, weights HWIO
([KH][KW][Cin/groups][Cout]). cases.txt lists: name N H W Cin Cout K stride pad groups.
Run:  /usr/bin/python3 tools/golden_conv.py
"""
import os

import numpy as np
import torch

from case_list import conv_cases

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures", "conv")

# The kGolden cases of tests/cases/conv_cases.h (square kernels): name, N, H, W, Cin, Cout, K, stride, pad, groups.
CASES = [(c["name"], c["N"], c["H"], c["W"], c["Cin"], c["Cout"], c["KH"], c["stride"], c["pad"], c["groups"])
         for c in conv_cases("kGolden")]
assert all(c["KH"] == c["KW"] for c in conv_cases("kGolden"))


def nhwc(t):
    return t.permute(0, 2, 3, 1).contiguous()


def hwio(w):
    return w.permute(2, 3, 1, 0).contiguous()


def save(name, what, t):
    np.save(os.path.join(OUT, f"{name}_{what}.npy"), t.detach().to(torch.float32).numpy())


def main():
    os.makedirs(OUT, exist_ok=True)
    gen = torch.Generator().manual_seed(20261214)
    lines = []
    for name, n, h, w_, cin, cout, k, s, p, g in CASES:
        x = torch.rand(n, cin, h, w_, generator=gen, dtype=torch.float32) * 2 - 1
        w = (torch.rand(cout, cin // g, k, k, generator=gen, dtype=torch.float32) * 2 - 1) / (k * (cin // g)) ** 0.5
        ho, wo = (h + 2 * p - k) // s + 1, (w_ + 2 * p - k) // s + 1
        gy = torch.rand(n, cout, ho, wo, generator=gen, dtype=torch.float32) * 2 - 1
        xd = x.double().requires_grad_(True)
        wd = w.double().requires_grad_(True)
        y = torch.nn.functional.conv2d(xd, wd, stride=s, padding=p, groups=g)
        assert y.shape == gy.shape, (name, y.shape, gy.shape)
        (y * gy.double()).sum().backward()
        save(name, "x", nhwc(x))
        save(name, "w", hwio(w))
        save(name, "gy", nhwc(gy))
        save(name, "y", nhwc(y))
        save(name, "gx", nhwc(xd.grad))
        save(name, "gw", hwio(wd.grad))
        lines.append(f"{name} {n} {h} {w_} {cin} {cout} {k} {s} {p} {g}")
    with open(os.path.join(OUT, "cases.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {len(CASES)} cases to {os.path.normpath(OUT)} (torch {torch.__version__})")


if __name__ == "__main__":
    main()
