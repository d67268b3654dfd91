#!/usr/bin/env python3
"""PyTorch definitions of the depth networks (KBNet, Monitored Distillation student) and PoseNet,
written from docs/reference-behaviour.md §Network to §PoseNet (NCHW, OIHW), used as an oracle for the C++ engine.

Module and parameter names follow the reference state dicts (§Checkpoint names), so
`DepthNet.state_dict()` keys read "sparse_to_dense_pool.pool_convs.0.conv.weight",
"encoder.calibrated_backprojection4.conv_image.conv_block.1.conv_pointwise.weight",
"decoder.deconv4.deconv.conv.conv.weight", ... exactly like the C++ ParamStore names.

  python3 tools/torch_models.py fixture [--out tests/fixtures/models]
      writes inputs, outputs and gradients for a 1x3x64x96 input with deterministic synthetic
      weights (synthetic_weights below = model/synthetic_weights.h), for the student and KBNet.
  python3 tools/torch_models.py count
      prints the parameter counts (5,332,463 / 6,957,780 / 4,063,104).
"""
import argparse
import math
import os
import sys

import numpy as np
import torch
import torch.nn.functional as F

# ---------------------------------------------------------------------------------------------------
# Configuration (mirrors model/depth_net_config.h; levels are 1-based)


def student_config(dataset="void"):
    c = dict(
        min_pool_sizes=[15, 17, 19, 21, 23], max_pool_sizes=[27, 29], s2d_filters=8, s2d_convs=3,
        image_filters=[48, 96, 192, 384, 384], depth_filters=[16, 32, 64, 128, 128],
        fused_filters=[48, 96, 192, 384, 384], convs_per_level=[1, 1, 1, 2, 2],
        backprojection_levels=[1, 2, 3, 4], depthwise_separable_levels=[4, 5],
        decoder_filters=[256, 128, 128, 64, 12], min_depth=0.1, max_depth=8.0,
        leaky_slope=0.2, reference_intrinsics_bug=True)
    if dataset == "kitti":
        c.update(min_pool_sizes=[5, 7, 9, 11, 13], max_pool_sizes=[15, 17], min_depth=1.5, max_depth=100.0)
    return c


def kbnet_config(dataset="void"):
    c = student_config(dataset)
    c.update(convs_per_level=[1, 1, 1, 1, 1], depthwise_separable_levels=[])
    return c


# ---------------------------------------------------------------------------------------------------
# Building blocks


class Conv(torch.nn.Module):
    """Bias-free conv, padding k//2 (the reference's net_utils.Conv2d without its activation)."""

    def __init__(self, cin, cout, k, stride):
        super().__init__()
        self.conv = torch.nn.Conv2d(cin, cout, k, stride=stride, padding=k // 2, bias=False)

    def forward(self, x):
        return self.conv(x)


class DSConv(torch.nn.Module):
    """Depthwise k x k (groups = cin, stride) then pointwise 1x1; no activation in between."""

    def __init__(self, cin, cout, k, stride):
        super().__init__()
        self.conv_depthwise = torch.nn.Conv2d(cin, cin, k, stride=stride, padding=k // 2, groups=cin, bias=False)
        self.conv_pointwise = torch.nn.Conv2d(cin, cout, 1, stride=1, padding=0, bias=False)

    def forward(self, x):
        return self.conv_pointwise(self.conv_depthwise(x))


class VGG(torch.nn.Module):
    def __init__(self, cin, cout, n_conv, stride, ds, slope):
        super().__init__()
        layers = []
        for i in range(n_conv):
            s = stride if i == n_conv - 1 else 1
            layers.append((DSConv if ds else Conv)(cin if i == 0 else cout, cout, 3, s))
        self.conv_block = torch.nn.Sequential(*layers)
        self.slope = slope

    def forward(self, x):
        for c in self.conv_block:
            x = F.leaky_relu(c(x), self.slope)
        return x


class SparseToDensePool(torch.nn.Module):
    def __init__(self, c):
        super().__init__()
        self.mins, self.maxs, self.slope = c["min_pool_sizes"], c["max_pool_sizes"], c["leaky_slope"]
        cin = len(self.mins) + len(self.maxs)
        convs = []
        for _ in range(c["s2d_convs"]):
            convs.append(Conv(cin, c["s2d_filters"], 1, 1))
            cin = c["s2d_filters"]
        self.pool_convs = torch.nn.Sequential(*convs)
        self.conv = Conv(c["s2d_filters"] + 2, c["s2d_filters"], 3, 1)

    def forward(self, x):
        z = x[:, 0:1]
        pools = []
        for s in self.mins:
            t = -F.max_pool2d(torch.where(z == 0, -999 * torch.ones_like(z), -z), s, stride=1, padding=s // 2)
            pools.append(torch.where(t == 999, torch.zeros_like(z), t))
        for s in self.maxs:
            pools.append(F.max_pool2d(z, s, stride=1, padding=s // 2))
        y = torch.cat(pools, dim=1)
        for c in self.pool_convs:
            y = F.leaky_relu(c(y), self.slope)
        return F.leaky_relu(self.conv(torch.cat([y, x], dim=1)), self.slope)


class KBBlock(torch.nn.Module):
    def __init__(self, c_img, c_dep, c_fused, n_img, n_dep, n_fused, n_conv, ds, slope):
        super().__init__()
        self.conv_image = VGG(c_img, n_img, n_conv, 2, ds, slope)
        self.conv_depth = VGG(c_dep + 3, n_dep, n_conv, 2, ds, slope)
        self.proj_depth = Conv(c_dep, 1, 1, 1)
        self.conv_fused = Conv(c_img + 3 + c_fused, n_fused, 1, 2)
        self.slope = slope


def camera_coordinates(k, h, w):
    """X = K^-1 [u v 1]^T on an h x w grid of integer pixel indices, N x 3 x h x w (float32)."""
    n = k.shape[0]
    v, u = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij")
    xy1 = torch.stack([u, v, torch.ones_like(u)], dim=0).view(1, 3, -1).repeat(n, 1, 1)
    return torch.matmul(torch.inverse(k), xy1).view(n, 3, h, w)


def scale_intrinsics(k, sx, sy):
    s = torch.tensor([[sx, 1.0, sx], [1.0, sy, sy], [1.0, 1.0, 1.0]], dtype=torch.float32)
    return k * s.view(1, 3, 3)


class Encoder(torch.nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c = c
        slope = c["leaky_slope"]
        kb = [l in c["backprojection_levels"] for l in range(1, 6)]
        ds = [l in c["depthwise_separable_levels"] for l in range(1, 6)]
        c_img, c_dep, c_fused = 3, c["s2d_filters"], 0
        self.has_conv0 = kb[0]
        if kb[0]:
            self.conv0_image = Conv(3, c["image_filters"][0], 3, 1)
            self.conv0_depth = Conv(c_dep, c["depth_filters"][0], 3, 1)
            c_img, c_dep = c["image_filters"][0], c["depth_filters"][0]
        self.kb, self.image_used = kb, [kb[i] and i < 4 and kb[i + 1] for i in range(5)]
        for i in range(5):
            n = c["convs_per_level"][i]
            if kb[i]:
                setattr(self, "calibrated_backprojection%d" % (i + 1),
                        KBBlock(c_img, c_dep, c_fused, c["image_filters"][i], c["depth_filters"][i],
                                c["fused_filters"][i], n, ds[i], slope))
                c_img, c_fused = c["image_filters"][i], c["fused_filters"][i]
            else:
                setattr(self, "conv%d_image" % (i + 1), VGG(c_fused or c_img, c["image_filters"][i], n, 2, ds[i], slope))
                setattr(self, "conv%d_depth" % (i + 1), VGG(c_dep, c["depth_filters"][i], n, 2, ds[i], slope))
                c_img, c_fused = c["image_filters"][i], 0
            c_dep = c["depth_filters"][i]

    def forward(self, image, depth, k):
        slope = self.c["leaky_slope"]
        H, W = image.shape[2], image.shape[3]
        H1, W1 = (H + 1) // 2, (W + 1) // 2
        I, D, Fu = image, depth, None
        if self.has_conv0:
            I = F.leaky_relu(self.conv0_image(image), slope)
            D = F.leaky_relu(self.conv0_depth(depth), slope)
        skips = []
        for i in range(5):
            if self.kb[i]:
                b = getattr(self, "calibrated_backprojection%d" % (i + 1))
                h, w = D.shape[2], D.shape[3]
                if i == 0:
                    kl = k
                elif self.c["reference_intrinsics_bug"] and i >= 2:
                    kl = scale_intrinsics(k, W1 / W, H1 / H)
                else:
                    kl = scale_intrinsics(k, w / W, h / H)
                X = camera_coordinates(kl, h, w)
                Dn = b.conv_depth(torch.cat([D, X], dim=1))
                z = F.leaky_relu(b.proj_depth(D), slope)
                xyz = X * z
                Fn = F.leaky_relu(b.conv_fused(torch.cat([I, xyz] + ([Fu] if Fu is not None else []), dim=1)), slope)
                In = b.conv_image(I) if self.image_used[i] else None
                skip = torch.cat([Fn, Dn], dim=1)
                I, D, Fu = In, Dn, Fn
            else:
                In = getattr(self, "conv%d_image" % (i + 1))(Fu if Fu is not None else I)
                Dn = getattr(self, "conv%d_depth" % (i + 1))(D)
                skip = torch.cat([In, Dn], dim=1)
                I, D, Fu = In, Dn, None
            skips.append(skip)
        return skips[-1], skips[:-1]


class DecoderBlock(torch.nn.Module):
    def __init__(self, cin, cskip, cout):
        super().__init__()
        self.deconv = torch.nn.Module()
        self.deconv.conv = Conv(cin, cout, 3, 1)
        self.conv = Conv(cout + cskip, cout, 3, 1)


class Decoder(torch.nn.Module):
    def __init__(self, c, latent, skip_channels):
        super().__init__()
        self.slope = c["leaky_slope"]
        cin = latent
        for j in range(4, -1, -1):
            cout = c["decoder_filters"][4 - j]
            setattr(self, "deconv%d" % j, DecoderBlock(cin, skip_channels[j - 1] if j > 0 else 0, cout))
            cin = cout
        self.output0 = Conv(cin, 1, 3, 1)

    def forward(self, x, skips, shape):
        for j in range(4, -1, -1):
            b = getattr(self, "deconv%d" % j)
            size = skips[j - 1].shape[2:4] if j > 0 else shape
            u = F.leaky_relu(b.deconv.conv(F.interpolate(x, size=tuple(size))), self.slope)
            x = F.leaky_relu(b.conv(torch.cat([u, skips[j - 1]], dim=1) if j > 0 else u), self.slope)
        return self.output0(x)


class DepthNet(torch.nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c = c
        self.sparse_to_dense_pool = SparseToDensePool(c)
        self.encoder = Encoder(c)
        skips = [c["fused_filters"][i] + c["depth_filters"][i] if (i + 1) in c["backprojection_levels"]
                 else c["image_filters"][i] + c["depth_filters"][i] for i in range(5)]
        self.decoder = Decoder(c, skips[4], skips[:4])

    def forward(self, image, sparse_depth, validity, k):
        f = self.sparse_to_dense_pool(torch.cat([sparse_depth, validity], dim=1))
        latent, skips = self.encoder(image, f, k)
        o = self.decoder(latent, skips, image.shape[2:4])
        m, M = self.c["min_depth"], self.c["max_depth"]
        return m / (torch.sigmoid(o) + m / M)


# ---------------------------------------------------------------------------------------------------
# Pose network (docs/reference-behaviour.md §PoseNet)


class ConvBN(torch.nn.Module):
    def __init__(self, cin, cout, k, stride):
        super().__init__()
        self.conv = torch.nn.Conv2d(cin, cout, k, stride=stride, padding=k // 2, bias=False)
        self.batch_norm = torch.nn.BatchNorm2d(cout, eps=1e-5, momentum=0.1)

    def forward(self, x):
        return F.relu(self.batch_norm(self.conv(x)))


class ResBlock(torch.nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.conv1 = ConvBN(cin, cout, 3, stride)
        self.conv2 = ConvBN(cout, cout, 3, 1)
        self.projection = Conv(cin, cout, 1, stride)

    def forward(self, x):
        b = self.conv2(self.conv1(x))
        sc = x if x.shape == b.shape else self.projection(x)
        return F.relu(b + sc)


class PoseEncoder(torch.nn.Module):
    def __init__(self, f=(16, 32, 64, 128, 256)):
        super().__init__()
        self.conv1 = ConvBN(6, f[0], 7, 2)
        for s in range(1, 5):
            blocks = [ResBlock(f[s - 1], f[s], 2 if s > 1 else 1), ResBlock(f[s], f[s], 1)]
            setattr(self, "blocks%d" % (s + 1), torch.nn.Sequential(*blocks))

    def forward(self, x):
        x = F.max_pool2d(self.conv1(x), 3, stride=2, padding=1)
        for s in range(2, 6):
            x = getattr(self, "blocks%d" % s)(x)
        return x


class PoseDecoder(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.conv = torch.nn.Sequential(ConvBN(256, 256, 3, 2), ConvBN(256, 256, 3, 2), Conv(256, 6, 1, 1))

    def forward(self, x):
        return 0.01 * torch.mean(self.conv(x), dim=[2, 3])


class PoseNet(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.encoder = PoseEncoder()
        self.decoder = PoseDecoder()

    def forward(self, image_target, image_source):
        return self.decoder(self.encoder(torch.cat([image_target, image_source], dim=1)))


# ---------------------------------------------------------------------------------------------------
# Deterministic synthetic weights, identical to model/synthetic_weights.cpp

M64 = (1 << 64) - 1


def fnv1a64(s):
    h = 1469598103934665603
    for c in s.encode():
        h = ((h ^ c) * 1099511628211) & M64
    return h


def splitmix64(z):
    """Vectorised splitmix64 on a numpy uint64 array (wrapping arithmetic)."""
    z = z + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def synthetic_q(name, numel, seed=0):
    h = np.uint64(fnv1a64(name) ^ seed)
    with np.errstate(over="ignore"):
        i = np.arange(numel, dtype=np.uint64)
        x = splitmix64(h + i * np.uint64(0x9E3779B97F4A7C15))
    return ((x >> np.uint64(11)) % np.uint64(257)).astype(np.int64) - 128


def synthetic_weights(model, seed=0):
    """Overwrites every parameter; conv weights are generated in HWIO order then laid out as OIHW."""
    with torch.no_grad():
        for name, p in model.named_parameters():
            if name.endswith(".batch_norm.weight"):
                v = 1.0 + synthetic_q(name, p.numel(), seed) / 1024.0
                p.copy_(torch.from_numpy(v.astype(np.float32)))
                continue
            if name.endswith(".batch_norm.bias"):
                p.copy_(torch.from_numpy((synthetic_q(name, p.numel(), seed) / 1024.0).astype(np.float32)))
                continue
            co, cg, kh, kw = p.shape
            sigma = math.sqrt(2.0 / (float(cg) * float(kh * kw)))
            scale = math.ldexp(1.0, int(math.floor(math.log2(sigma * math.sqrt(3.0)) + 0.5))) / 128
            hwio = (synthetic_q(name, p.numel(), seed).astype(np.float64) * scale).reshape(kh, kw, cg, co)
            p.copy_(torch.from_numpy(np.ascontiguousarray(hwio.transpose(3, 2, 0, 1)).astype(np.float32)))


def oihw_to_hwio(t):
    return np.ascontiguousarray(t.detach().numpy().transpose(2, 3, 1, 0))


def to_hwio(name, t):
    return oihw_to_hwio(t) if t.dim() == 4 else t.detach().numpy()


# ---------------------------------------------------------------------------------------------------
# Fixture

GRAD_PARAMS = [
    "sparse_to_dense_pool.pool_convs.0.conv.weight",
    "sparse_to_dense_pool.conv.conv.weight",
    "encoder.conv0_depth.conv.weight",
    "encoder.calibrated_backprojection1.conv_fused.conv.weight",
    "encoder.calibrated_backprojection2.proj_depth.conv.weight",
    "encoder.calibrated_backprojection3.conv_depth.conv_block.0.conv.weight",
    "decoder.deconv0.conv.conv.weight",
    "decoder.output0.conv.weight",
]
GRAD_PARAMS_STUDENT = GRAD_PARAMS + [
    "encoder.calibrated_backprojection4.conv_depth.conv_block.0.conv_depthwise.weight",
    "encoder.conv5_image.conv_block.1.conv_depthwise.weight",
]
GRAD_PARAMS_KBNET = GRAD_PARAMS + ["encoder.calibrated_backprojection4.proj_depth.conv.weight"]


POSE_GRAD_PARAMS = ["encoder.conv1.conv.weight", "encoder.conv1.batch_norm.weight", "encoder.blocks3.0.projection.conv.weight",
                    "encoder.blocks5.1.conv2.batch_norm.bias", "decoder.conv.2.conv.weight"]
POSE_BUFFERS = ["encoder.conv1.batch_norm.running_mean", "encoder.blocks4.1.conv1.batch_norm.running_var"]


def pose_image(k, N=2, H=192, W=256):
    """Deterministic test image k, [N][H][W][3] NHWC: ((hash(n, y, x, c) >> 8) / 2^24), exact in float32."""
    n, y, x, c = np.meshgrid(np.arange(N), np.arange(H), np.arange(W), np.arange(3), indexing="ij")
    h = (((n * 131 + y * 17 + x * 29 + c * 71 + k * 1013) * 2654435761) % (1 << 32)) >> 8
    return (h.astype(np.float64) / (1 << 24)).astype(np.float32)


def fixture_inputs(H=64, W=96, n_points=300, seed=5):
    rng = np.random.default_rng(seed)
    image = rng.random((1, H, W, 3), dtype=np.float32)
    sparse = np.zeros((1, H, W, 1), np.float32)
    idx = rng.choice(H * W, n_points, replace=False)
    sparse.reshape(-1)[idx] = (0.5 + 4.5 * rng.random(n_points)).astype(np.float32)
    valid = (sparse > 0).astype(np.float32)
    K = np.array([[[101.5, 0.0, 47.25], [0.0, 99.0, 31.5], [0.0, 0.0, 1.0]]], np.float32)
    return image, sparse, valid, K


def nchw(a):
    return torch.from_numpy(np.ascontiguousarray(a.transpose(0, 3, 1, 2)))


def run_depth(cfg, image, sparse, valid, K, grad_names, seed=0):
    net = DepthNet(cfg)
    synthetic_weights(net, seed)
    d = net(nchw(image), nchw(sparse), nchw(valid), torch.from_numpy(K))
    loss = d.mean()
    loss.backward()
    params = dict(net.named_parameters())
    grads = {n: to_hwio(n, params[n].grad) for n in grad_names}
    return d.detach().numpy().transpose(0, 2, 3, 1), grads


def cmd_fixture(out):
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(0)
    image, sparse, valid, K = fixture_inputs()
    for n, a in [("image", image), ("sparse_depth", sparse), ("validity", valid), ("K", K)]:
        np.save(os.path.join(out, n + ".npy"), a)
    for tag, cfg, names in [("student", student_config(), GRAD_PARAMS_STUDENT),
                            ("kbnet", kbnet_config(), GRAD_PARAMS_KBNET)]:
        d, grads = run_depth(cfg, image, sparse, valid, K, names)
        np.save(os.path.join(out, tag + "_depth.npy"), np.ascontiguousarray(d.astype(np.float32)))
        for n, g in grads.items():
            np.save(os.path.join(out, "%s_grad__%s.npy" % (tag, n)), g.astype(np.float32))
        print("%s: depth range [%.4f, %.4f], %d gradients" % (tag, d.min(), d.max(), len(grads)))
    # PoseNet (batch norm in training mode): pose vector, running statistics after one forward, and
    # gradients of sum(pose · c) for a fixed c, on (image, image flipped left-right).
    pose = PoseNet().train()
    synthetic_weights(pose, 0)
    vec = pose(nchw(pose_image(0)), nchw(pose_image(1)))
    c = torch.tensor([[1.0, -2.0, 3.0, 0.5, -1.5, 2.5]])
    (vec * c).sum().backward()
    np.save(os.path.join(out, "pose_vector.npy"), vec.detach().numpy().astype(np.float32))
    sd = dict(pose.named_parameters())
    for n in POSE_GRAD_PARAMS:
        np.save(os.path.join(out, "pose_grad__%s.npy" % n), to_hwio(n, sd[n].grad).astype(np.float32))
    bufs = dict(pose.named_buffers())
    for n in POSE_BUFFERS:
        np.save(os.path.join(out, "pose_buffer__%s.npy" % n), bufs[n].numpy().astype(np.float32))
    print("posenet: pose vector", vec.detach().numpy().ravel())
    with open(os.path.join(out, "README.md"), "w") as f:
        f.write("Generated by `python3 tools/torch_models.py fixture` (torch %s): inputs (NHWC), depth outputs of\n"
                "the student and KBNet (VOID config, reference_intrinsics_bug=True) with the synthetic weights of\n"
                "model/synthetic_weights.h (seed 0), and gradients (HWIO) of mean(depth) w.r.t. the named\n"
                "parameters (file name: <model>_grad__<parameter>.npy); PoseNet (training-mode batch norm) on\n"
                "(pose_image(0), pose_image(1)) (2x192x256, formula in tools/torch_models.py): pose_vector.npy, gradients of sum(pose * [1,-2,3,0.5,-1.5,2.5]) and\n"
                "running statistics after the forward pass.\n" % torch.__version__)


def cmd_count():
    for tag, net in [("student", DepthNet(student_config())), ("kbnet", DepthNet(kbnet_config())),
                     ("posenet", PoseNet())]:
        print(tag, sum(p.numel() for p in net.parameters()))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fixture")
    f.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "models"))
    sub.add_parser("count")
    a = ap.parse_args()
    if a.cmd == "fixture":
        cmd_fixture(a.out)
    else:
        cmd_count()


if __name__ == "__main__":
    sys.exit(main())
