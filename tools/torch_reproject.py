"""The reference's temporal reprojection in PyTorch, shared by the golden-fixture and timing scripts:
backproject pixel (u, v) with K^-1 and the depth d, move it with K~ T (K~ = K padded to 4x4), divide by
z + 1e-7. depth [N,1,H,W], K [N,3,3], T [N,4,4] -> pixel coordinates [N,2,H*W] (x row, then y), in the
dtype of depth."""
import torch


def reproject(depth, K, T):
    n, _, h, w = depth.shape
    dt = depth.dtype
    v, u = torch.meshgrid(torch.arange(h, dtype=dt), torch.arange(w, dtype=dt), indexing="ij")
    xy1 = torch.stack([u.reshape(-1), v.reshape(-1), torch.ones(h * w, dtype=dt)], 0).expand(n, 3, h * w)
    P = torch.matmul(torch.inverse(K), xy1) * depth.reshape(n, 1, -1)
    P = torch.cat([P, torch.ones(n, 1, h * w, dtype=dt)], 1)
    Kh = torch.zeros(n, 4, 4, dtype=dt)
    Kh[:, 0:3, 0:3] = K
    Kh[:, 3, 3] = 1
    Q = torch.matmul(torch.matmul(Kh, T)[:, 0:3, :], P)
    return Q[:, 0:2, :] / (Q[:, 2:3, :] + 1e-7)
