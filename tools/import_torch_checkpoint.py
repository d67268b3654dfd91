#!/usr/bin/env python3
"""Converts the reference implementation's PyTorch checkpoints into a .mondi checkpoint
(docs/checkpoint-format.md).

  python3 tools/import_torch_checkpoint.py --depth depth_model-100000.pth [--pose pose_model-100000.pth] \
      --model student|kbnet --dataset void|kitti --output imported.mondi

Depth checkpoint: dict with sparse_to_dense_pool_state_dict, encoder_state_dict, decoder_state_dict
(keys carry DataParallel's 'module.' prefix); pose checkpoint: encoder_state_dict, decoder_state_dict
(docs/reference-behaviour.md §Checkpoint names). Conv weights OIHW -> HWIO; depthwise-separable aliases ('conv.0.weight',
'conv.1.weight' next to conv_depthwise/conv_pointwise) and 'num_batches_tracked' are dropped. Every
expected parameter must be present with the expected shape (checked against tools/torch_models.py).

  python3 tools/import_torch_checkpoint.py --selftest OUT_DIR
      writes a reference-layout checkpoint of the student with the synthetic weights (seed 0), imports
      it and checks the result; `mondi infer` on it reproduces tests/fixtures/models/student_depth.npy.
"""
import argparse
import os
import re
import struct
import sys
import zlib

import numpy as np

MAGIC, TRAILER, VERSION = b"MONDICKP", b"MONDIEND", 1


def write_mondi(path, meta, tensors):
    """meta: dict str->str; tensors: list of (name, float32/float64 numpy array). Atomic write."""
    buf = bytearray(MAGIC + struct.pack("<I", VERSION))
    buf += struct.pack("<I", len(meta))
    for k in sorted(meta):
        kb, vb = k.encode(), str(meta[k]).encode()
        buf += struct.pack("<I", len(kb)) + kb + struct.pack("<I", len(vb)) + vb
    buf += struct.pack("<I", len(tensors))
    for name, a in tensors:
        a = np.ascontiguousarray(a)
        if a.dtype not in (np.float32, np.float64):
            a = a.astype(np.float32)
        data = a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
        nb = name.encode()
        buf += struct.pack("<I", len(nb)) + nb
        buf += struct.pack("<BB", 0 if a.dtype == np.float32 else 1, a.ndim)
        buf += struct.pack("<%dq" % a.ndim, *a.shape)
        buf += struct.pack("<QI", len(data), zlib.crc32(data) & 0xFFFFFFFF) + data
    crc = zlib.crc32(bytes(buf)) & 0xFFFFFFFF
    buf += TRAILER + struct.pack("<I", crc)
    tmp = "%s.tmp%d" % (path, os.getpid())
    with open(tmp, "wb") as f:
        f.write(buf)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_mondi(path):
    with open(path, "rb") as f:
        b = f.read()
    if b[:8] != MAGIC:
        raise ValueError("%s: not a mondi checkpoint" % path)
    pos = 12
    meta, tensors = {}, []

    def u32():
        nonlocal pos
        v = struct.unpack_from("<I", b, pos)[0]
        pos += 4
        return v

    def s():
        nonlocal pos
        n = u32()
        v = b[pos:pos + n].decode()
        pos += n
        return v

    for _ in range(u32()):
        k = s()
        meta[k] = s()
    for _ in range(u32()):
        name = s()
        dt, rank = struct.unpack_from("<BB", b, pos)
        pos += 2
        shape = struct.unpack_from("<%dq" % rank, b, pos)
        pos += 8 * rank
        n, crc = struct.unpack_from("<QI", b, pos)
        pos += 12
        data = b[pos:pos + n]
        pos += n
        if zlib.crc32(data) & 0xFFFFFFFF != crc:
            raise ValueError("%s: CRC mismatch in tensor '%s'" % (path, name))
        tensors.append((name, np.frombuffer(data, np.float32 if dt == 0 else np.float64).reshape(shape)))
    return meta, tensors


def strip_state_dict(sd, what):
    out = {}
    for k, v in sd.items():
        k = k[len("module."):] if k.startswith("module.") else k
        if k.endswith("num_batches_tracked"):
            continue
        m = re.match(r"(.*)\.conv\.([01])\.weight$", k)
        if m and (m.group(1) + (".conv_depthwise.weight" if m.group(2) == "0" else ".conv_pointwise.weight")) in \
                {kk[len("module."):] if kk.startswith("module.") else kk for kk in sd}:
            continue  # alias of a depthwise-separable part
        out[k] = v.detach().cpu().numpy() if hasattr(v, "detach") else np.asarray(v)
    return out


def to_hwio(a):
    return np.ascontiguousarray(a.transpose(2, 3, 1, 0)) if a.ndim == 4 else np.ascontiguousarray(a)


def convert(expected, parts, prefix, source):
    """expected: {name: torch-layout shape}; parts: {module prefix: stripped state dict}."""
    flat = {}
    for mod, sd in parts.items():
        for k, v in sd.items():
            flat[(mod + "." if mod else "") + k] = v
    missing = [n for n in expected if n not in flat]
    extra = [n for n in flat if n not in expected]
    if missing:
        raise SystemExit("%s: missing tensors %s" % (source, ", ".join(missing[:5])))
    if extra:
        raise SystemExit("%s: unexpected tensors %s" % (source, ", ".join(extra[:5])))
    out = []
    for n, shape in expected.items():
        if tuple(flat[n].shape) != tuple(shape):
            raise SystemExit("%s: tensor '%s' has shape %s, expected %s" % (source, n, flat[n].shape, tuple(shape)))
        out.append((prefix + n, to_hwio(flat[n].astype(np.float32))))
    return out


def expected_shapes(net):
    return {k: tuple(v.shape) for k, v in net.state_dict().items() if not k.endswith("num_batches_tracked")}


def shapes_of(parts):
    """The shapes the stripped state dicts carry, for when torch (and so tools/torch_models.py) is absent."""
    return {(mod + "." if mod else "") + k: tuple(v.shape) for mod, sd in parts.items() for k, v in sd.items()}


def expected_from_torch_models(kind, cfg, parts):
    """{name: torch-layout shape} of tools/torch_models.py's DepthNet(cfg) / PoseNet; without torch, shapes_of(parts)."""
    try:
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import torch_models as tm
    except ImportError:
        return shapes_of(parts)
    return expected_shapes(tm.DepthNet(cfg) if kind == "depth" else tm.PoseNet())


def config_kv(c, name):
    j = lambda v: ",".join(str(x) for x in v)
    return {
        "name": name, "min_pool_sizes": j(c["min_pool_sizes"]), "max_pool_sizes": j(c["max_pool_sizes"]),
        "s2d_filters": str(c["s2d_filters"]), "s2d_convs": str(c["s2d_convs"]),
        "image_filters": j(c["image_filters"]), "depth_filters": j(c["depth_filters"]),
        "fused_filters": j(c["fused_filters"]), "convs_per_level": j(c["convs_per_level"]),
        "backprojection_levels": j(c["backprojection_levels"]),
        "depthwise_separable_levels": j(c["depthwise_separable_levels"]),
        "decoder_filters": j(c["decoder_filters"]), "min_depth": repr(float(c["min_depth"])),
        "max_depth": repr(float(c["max_depth"])), "activation": "leaky_relu",
        "leaky_slope": repr(float(c["leaky_slope"])), "initializer": "xavier_normal",
        "reference_intrinsics_bug": "1",
    }


def convert_checkpoints(ck, pk, cfg, model, depth_source, pose_source=None, torch_shapes=True):
    """The conversion without file access: ck / pk are the loaded depth / pose checkpoint dicts (values torch
    tensors or numpy arrays; pk may be None), cfg a tools/torch_models.py configuration. Returns (meta, tensors).
    The expected shapes come from tools/torch_models.py when torch_shapes and torch is importable, else from
    the arrays themselves."""
    expected = expected_from_torch_models if torch_shapes else (lambda kind, cfg, parts: shapes_of(parts))
    meta = {"format": "mondi-import", "source.depth": os.path.basename(depth_source)}
    meta.update({"depth_net." + k: v for k, v in config_kv(cfg, model).items()})
    meta["step"] = str(int(ck.get("train_step", 0)))
    parts = {"sparse_to_dense_pool": strip_state_dict(ck["sparse_to_dense_pool_state_dict"], "s2d"),
             "encoder": strip_state_dict(ck["encoder_state_dict"], "encoder"),
             "decoder": strip_state_dict(ck["decoder_state_dict"], "decoder")}
    tensors = convert(expected("depth", cfg, parts), parts, "depth.", depth_source)
    if pk is not None:
        parts = {"encoder": strip_state_dict(pk["encoder_state_dict"], "encoder"),
                 "decoder": strip_state_dict(pk["decoder_state_dict"], "decoder")}
        tensors += convert(expected("pose", cfg, parts), parts, "pose.", pose_source)
        meta["source.pose"] = os.path.basename(pose_source)
    return meta, tensors


def import_checkpoints(depth_path, pose_path, model, dataset, output):
    import torch
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import torch_models as tm
    cfg = tm.student_config(dataset) if model == "student" else tm.kbnet_config(dataset)
    ck = torch.load(depth_path, map_location="cpu")
    pk = torch.load(pose_path, map_location="cpu") if pose_path else None
    meta, tensors = convert_checkpoints(ck, pk, cfg, model, depth_path, pose_path)
    write_mondi(output, meta, tensors)
    print("wrote %s: %d tensors, %d parameters" % (output, len(tensors), sum(a.size for _, a in tensors)))


def write_parity_inputs(out_dir):
    """The model parity fixture quantised to the encodings `mondi infer` reads: out_dir/image.png (8-bit),
    sparse.png (16-bit, metres x 256), K.txt. Returns (image uint8 HxWx3, sparse uint16 HxW, K [1][3][3])."""
    from PIL import Image
    fx = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures", "models")
    img8 = np.round(np.load(os.path.join(fx, "image.npy"))[0] * 255).astype(np.uint8)
    z16 = np.floor(np.load(os.path.join(fx, "sparse_depth.npy"))[0, :, :, 0] * 256).astype(np.uint16)
    K = np.load(os.path.join(fx, "K.npy"))
    Image.fromarray(img8).save(os.path.join(out_dir, "image.png"))
    Image.fromarray(z16).save(os.path.join(out_dir, "sparse.png"))
    np.savetxt(os.path.join(out_dir, "K.txt"), K[0])
    return img8, z16, K


def selftest(out_dir):
    import torch
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import torch_models as tm
    os.makedirs(out_dir, exist_ok=True)
    net = tm.DepthNet(tm.student_config("void"))
    tm.synthetic_weights(net, 0)

    def ref_layout(module):
        sd = {"module." + k: v for k, v in module.state_dict().items()}
        for k in list(sd):  # the reference's DS modules also expose conv.0 / conv.1 aliases
            if k.endswith(".conv_depthwise.weight"):
                sd[k.replace(".conv_depthwise.weight", ".conv.0.weight")] = sd[k]
            if k.endswith(".conv_pointwise.weight"):
                sd[k.replace(".conv_pointwise.weight", ".conv.1.weight")] = sd[k]
        return sd

    depth_path = os.path.join(out_dir, "depth_model-0.pth")
    torch.save({"train_step": 0, "sparse_to_dense_pool_state_dict": ref_layout(net.sparse_to_dense_pool),
                "encoder_state_dict": ref_layout(net.encoder), "decoder_state_dict": ref_layout(net.decoder)},
               depth_path)
    pose = tm.PoseNet()
    tm.synthetic_weights(pose, 0)
    pose_path = os.path.join(out_dir, "pose_model-0.pth")
    torch.save({"train_step": 0, "encoder_state_dict": ref_layout(pose.encoder),
                "decoder_state_dict": ref_layout(pose.decoder)}, pose_path)
    out = os.path.join(out_dir, "imported.mondi")
    import_checkpoints(depth_path, pose_path, "student", "void", out)
    meta, tensors = read_mondi(out)
    got = dict(tensors)
    for k, v in net.state_dict().items():
        assert np.array_equal(got["depth." + k], to_hwio(v.numpy())), k
    assert sum(a.size for n, a in tensors if n.startswith("depth.")) == 5332463
    # Inputs for `mondi infer`: the parity fixture quantised to the PNG encodings, and the torch output on them.
    img8, z16, K = write_parity_inputs(out_dir)
    z = z16.astype(np.float32)[None, :, :, None] / 256
    with torch.no_grad():
        d = net(tm.nchw(img8.astype(np.float32)[None] / 255), tm.nchw(z), tm.nchw((z > 0).astype(np.float32)),
                torch.from_numpy(K))
    np.save(os.path.join(out_dir, "expected_depth.npy"), d.numpy()[0, 0])
    print("selftest ok:", out)
    print("check the C++ side with: mondi infer --checkpoint %s --image %s/image.png --sparse_depth %s/sparse.png "
          "--intrinsics %s/K.txt --output_dir %s/out --save_npy   (compare out/image_depth.npy with expected_depth.npy)"
          % (out, out_dir, out_dir, out_dir, out_dir))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--depth", help="reference depth checkpoint (.pth)")
    ap.add_argument("--pose", help="reference pose checkpoint (.pth), optional")
    ap.add_argument("--model", choices=["student", "kbnet"], default="student")
    ap.add_argument("--dataset", choices=["void", "kitti"], default="void")
    ap.add_argument("--output", help=".mondi file to write")
    ap.add_argument("--selftest", metavar="OUT_DIR")
    a = ap.parse_args()
    if a.selftest:
        return selftest(a.selftest)
    if not a.depth or not a.output:
        ap.error("--depth and --output are required")
    import_checkpoints(a.depth, a.pose, a.model, a.dataset, a.output)


if __name__ == "__main__":
    sys.exit(main())
