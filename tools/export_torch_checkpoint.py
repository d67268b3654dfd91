#!/usr/bin/env python3
"""Converts a .mondi checkpoint (docs/checkpoint-format.md; trainer-written `format=mondi-train` or imported)
into the checkpoint files of the reference PyTorch code, the inverse of tools/import_torch_checkpoint.py.

  /usr/bin/python3 tools/export_torch_checkpoint.py --checkpoint last.mondi --output_dir exported [--step N]
      writes exported/depth_model-<step>.pth (train_step, sparse_to_dense_pool_state_dict, encoder_state_dict,
      decoder_state_dict) and, when the checkpoint holds pose.* tensors, exported/pose_model-<step>.pth
      (train_step, encoder_state_dict, decoder_state_dict); <step> is the checkpoint's `step` unless --step
      is given. Prints the reference command-line flags that rebuild the depth network. --legacy_serialization
      writes torch's pre-1.6 (non-zip) format, for the torch 1.3 environment the KBNet README lists. The student goes to
      alexklwong/mondi-python (src/mondi_model.py, --encoder_type kbnet --decoder_type kbnet), KBNet to
      alexklwong/calibrated-backprojection-network (src/kbnet_model.py), PoseNet to mondi-python's
      src/posenet_model.py (encoder_type resnet18, as src/mondi.py builds it).

Layout written (what the reference modules save and load with strict load_state_dict):
  - every key carries DataParallel's 'module.' prefix (the models wrap each part in torch.nn.DataParallel);
  - conv weights HWIO -> OIHW (torch.nn.Conv2d);
  - a depthwise-separable conv is saved under conv_depthwise.weight, conv_pointwise.weight and the
    aliases conv.0.weight, conv.1.weight of the same tensors (net_utils.DepthwiseSeparableConv2d also
    registers them as the torch.nn.Sequential `conv`);
  - every batch norm gets num_batches_tracked (int64 scalar, 0: mondi does not count batches; the
    reference's momentum 0.1 never reads it);
  - no optimizer_state_dict (the reference's restore falls back to the weights alone without it).
Refused (message, exit 1): a configuration the reference networks cannot build: activation other than
leaky_relu with slope 0.2, reference_intrinsics_bug=0 (the reference always scales K that way),
fused_filters != image_filters, for KBNet anything but one conv per level and no depthwise-separable
level; non-float32 tensors; tensors other than depth.*, pose.* and the trainer's bookkeeping (adam_*,
stats.*, which the reference checkpoint has no place for and which are left out).

The mapping works on numpy arrays; torch is imported only to save (and, when present, to check the result
against tools/torch_models.py through the import script).

  python3 tools/export_torch_checkpoint.py --roundtrip_selftest OUT_DIR --mondi_bin build/mondi
      numpy only: builds trainer-like checkpoints (student with PoseNet, KBNet) from the parameter lists
      and configurations `mondi model-info --list_params --config` prints, with seeded random values,
      exports each to the reference layout (dicts of arrays), converts that back with the import script's
      own conversion, and checks every tensor bit for bit, the step and every depth_net.* value (numbers as
      float64 bits), then exports the re-imported checkpoint again and checks the layouts are identical.
      Leaves OUT_DIR/student.mondi and OUT_DIR/kbnet.mondi for tools/check_torch_export.py.
"""
import argparse
import collections
import os
import re
import struct
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import import_torch_checkpoint as imp  # noqa: E402  (numpy-only at import time)

DEPTH_PARTS = ("sparse_to_dense_pool", "encoder", "decoder")
POSE_PARTS = ("encoder", "decoder")
BN_ORDER = ("weight", "bias", "running_mean", "running_var", "num_batches_tracked")
FLOAT_KEYS = ("min_depth", "max_depth", "leaky_slope")
IGNORED = ("adam_", "stats.")  # optimiser moments and trainer statistics: not part of the networks
INT_LIST_KEYS = ("min_pool_sizes", "max_pool_sizes", "image_filters", "depth_filters", "fused_filters",
                 "convs_per_level", "backprojection_levels", "depthwise_separable_levels", "decoder_filters")


class Refused(Exception):
    pass


# ---------------------------------------------------------------------------------------------------
# Configuration: .mondi depth_net.* metadata -> tools/torch_models.py config dict -> reference kwargs


def config_from_meta(meta, source):
    kv = {k[len("depth_net."):]: v for k, v in meta.items() if k.startswith("depth_net.")}
    if not kv:
        raise Refused("%s: no depth_net.* metadata (not a depth-network checkpoint)" % source)
    need = set(INT_LIST_KEYS) | set(FLOAT_KEYS) | {"name", "s2d_filters", "s2d_convs", "activation",
                                                    "initializer", "reference_intrinsics_bug"}
    missing = sorted(need - set(kv))
    if missing:
        raise Refused("%s: depth_net metadata lacks %s" % (source, ", ".join(missing)))
    c = {}
    for k in INT_LIST_KEYS:
        c[k] = [int(x) for x in kv[k].split(",")] if kv[k].strip() else []
    for k in FLOAT_KEYS:
        c[k] = float(kv[k])
    c["s2d_filters"], c["s2d_convs"] = int(float(kv["s2d_filters"])), int(float(kv["s2d_convs"]))
    c["reference_intrinsics_bug"] = float(kv["reference_intrinsics_bug"]) != 0
    c["name"], c["activation"], c["initializer"] = kv["name"], kv["activation"], kv["initializer"]
    return c


def reference_kwargs(c, source):
    """Constructor arguments (= command-line flags) of the reference model that builds this network."""
    why = []
    if c["name"] not in ("student", "kbnet"):
        why.append("name '%s' (the reference has the student and KBNet)" % c["name"])
    if c["activation"] != "leaky_relu" or c["leaky_slope"] != 0.2:
        why.append("activation %s with slope %r (the reference's leaky_relu has slope 0.2)"
                   % (c["activation"], c["leaky_slope"]))
    if not c["reference_intrinsics_bug"]:
        why.append("reference_intrinsics_bug=0 (the reference networks always use the half-resolution K on the "
                   "1/4 and 1/8 grids; these weights were trained with the corrected K)")
    if c["fused_filters"] != c["image_filters"]:
        why.append("fused_filters %s != image_filters %s (the reference copies the image filters)"
                   % (c["fused_filters"], c["image_filters"]))
    if c["initializer"] not in ("xavier_normal", "kaiming_normal"):
        why.append("initializer '%s'" % c["initializer"])
    if c["name"] == "kbnet" and (c["convs_per_level"] != [1] * 5 or c["depthwise_separable_levels"]):
        why.append("KBNet with convs_per_level %s and depthwise_separable_levels %s (the KBNet reference has "
                   "one conv per level and no depthwise-separable convs)"
                   % (c["convs_per_level"], c["depthwise_separable_levels"]))
    if why:
        raise Refused("%s: the reference networks cannot express %s" % (source, "; ".join(why)))
    kw = collections.OrderedDict([
        ("input_channels_image", 3), ("input_channels_depth", 2),
        ("min_pool_sizes_sparse_to_dense_pool", c["min_pool_sizes"]),
        ("max_pool_sizes_sparse_to_dense_pool", c["max_pool_sizes"]),
        ("n_convolution_sparse_to_dense_pool", c["s2d_convs"]),
        ("n_filter_sparse_to_dense_pool", c["s2d_filters"]),
        ("n_filters_encoder_image", c["image_filters"]), ("n_filters_encoder_depth", c["depth_filters"]),
        # the reference counts backprojection resolutions from 0 and depthwise-separable ones from 1
        ("resolutions_backprojection", [l - 1 for l in c["backprojection_levels"]]),
        ("n_filters_decoder", c["decoder_filters"]),
        ("min_predict_depth", c["min_depth"]), ("max_predict_depth", c["max_depth"]),
        ("weight_initializer", c["initializer"]), ("activation_func", "leaky_relu")])
    if c["name"] == "student":
        kw.update([("encoder_type", ["kbnet"]), ("n_convolutions_encoder", c["convs_per_level"]),
                   ("resolutions_depthwise_separable_encoder", c["depthwise_separable_levels"] or [-1]),
                   ("decoder_type", ["kbnet"]), ("n_resolution_decoder", 1),
                   ("resolutions_depthwise_separable_decoder", [-1])])
    else:
        kw["deconv_type"] = "up"
    return kw


def reference_flags(kw):
    out = []
    for k, v in kw.items():
        out.append("--%s %s" % (k, " ".join(str(x) for x in v) if isinstance(v, list) else v))
    return " ".join(out)


# ---------------------------------------------------------------------------------------------------
# Tensors: .mondi (HWIO, no aliases) -> reference state dicts (OIHW, module. prefix, aliases, counters)


def to_oihw(a):
    if a.ndim == 0:
        return a  # num_batches_tracked (np.ascontiguousarray would make it 1-d)
    return np.ascontiguousarray(a.transpose(3, 2, 0, 1)) if a.ndim == 4 else np.ascontiguousarray(a)


def reference_state_dict(named):
    """named: list of (name inside the part, HWIO array) in file order -> OrderedDict in the reference's layout.
    Parameters of one module stay together in the order the reference registers them."""
    modules = collections.OrderedDict()
    for name, a in named:
        mod, _, leaf = name.rpartition(".")
        modules.setdefault(mod, collections.OrderedDict())[leaf] = a
    sd = collections.OrderedDict()
    for mod, leaves in modules.items():
        if mod.endswith(".batch_norm") or mod == "batch_norm":
            if set(leaves) != set(BN_ORDER[:4]):
                raise Refused("batch norm '%s' has %s, expected %s" % (mod, sorted(leaves), list(BN_ORDER[:4])))
            leaves = collections.OrderedDict((k, leaves[k]) for k in BN_ORDER[:4])
            leaves["num_batches_tracked"] = np.array(0, dtype=np.int64)
        for leaf, a in leaves.items():
            sd["module.%s.%s" % (mod, leaf)] = to_oihw(a)
        if mod.endswith("conv_pointwise"):
            base = mod[:-len("conv_pointwise")]
            dw, pw = "module.%sconv_depthwise.weight" % base, "module.%sconv_pointwise.weight" % base
            if dw in sd and pw in sd:  # net_utils.DepthwiseSeparableConv2d: self.conv = Sequential(dw, pw)
                sd["module.%sconv.0.weight" % base] = sd[dw]
                sd["module.%sconv.1.weight" % base] = sd[pw]
    return sd


def split_parts(tensors, prefix, parts, source):
    grouped = collections.OrderedDict((p, []) for p in parts)
    for name, a in tensors:
        if not name.startswith(prefix):
            continue
        part, _, rest = name[len(prefix):].partition(".")
        if part not in grouped or not rest:
            raise Refused("%s: tensor '%s' belongs to none of %s" % (source, name, ", ".join(parts)))
        if a.dtype != np.float32:
            raise Refused("%s: tensor '%s' is %s (the reference stores float32)" % (source, name, a.dtype))
        grouped[part].append((rest, a))
    return grouped


def to_reference(meta, tensors, source, step=None):
    """-> (cfg, kwargs, depth checkpoint dict, pose checkpoint dict or None, step); values numpy arrays."""
    for name, _ in tensors:
        if not (name.startswith("depth.") or name.startswith("pose.") or name.startswith(IGNORED)):
            raise Refused("%s: unexpected tensor '%s'" % (source, name))
    cfg = config_from_meta(meta, source)
    kw = reference_kwargs(cfg, source)
    step = int(meta.get("step", "0")) if step is None else int(step)
    depth = split_parts(tensors, "depth.", DEPTH_PARTS, source)
    empty = [p for p, v in depth.items() if not v]
    if empty:
        raise Refused("%s: no depth.%s.* tensors" % (source, empty[0]))
    ck = collections.OrderedDict([("train_step", step)])
    for p in DEPTH_PARTS:
        ck[p + "_state_dict"] = reference_state_dict(depth[p])
    pk = None
    if any(n.startswith("pose.") for n, _ in tensors):
        pose = split_parts(tensors, "pose.", POSE_PARTS, source)
        pk = collections.OrderedDict([("train_step", step)])
        for p in POSE_PARTS:
            pk[p + "_state_dict"] = reference_state_dict(pose[p])
    return cfg, kw, ck, pk, step


def back_to_mondi(cfg, ck, pk, step, torch_shapes):
    """The import script's own conversion of the reference dicts -> (meta, tensors)."""
    return imp.convert_checkpoints(ck, pk, cfg, cfg["name"], "depth_model-%d.pth" % step,
                                   "pose_model-%d.pth" % step if pk is not None else None, torch_shapes)


def compare(meta, tensors, meta2, tensors2, what):
    """Every depth./pose. tensor bit for bit (dtype, shape, bytes), the step, every depth_net.* value."""
    src = collections.OrderedDict((n, a) for n, a in tensors if not n.startswith(IGNORED))
    got = dict(tensors2)
    if set(src) != set(got):
        raise AssertionError("%s: tensor names differ: only in source %s, only after the round trip %s"
                             % (what, sorted(set(src) - set(got))[:5], sorted(set(got) - set(src))[:5]))
    for n, a in src.items():
        b = got[n]
        if a.dtype != b.dtype or a.shape != b.shape or a.tobytes() != b.tobytes():
            raise AssertionError("%s: tensor '%s' differs (%s %s vs %s %s)" % (what, n, a.dtype, a.shape, b.dtype, b.shape))
    if meta.get("step", "0") != meta2["step"]:
        raise AssertionError("%s: step %s became %s" % (what, meta.get("step"), meta2["step"]))
    keys = sorted(k for k in meta if k.startswith("depth_net."))
    if keys != sorted(k for k in meta2 if k.startswith("depth_net.")):
        raise AssertionError("%s: depth_net keys differ" % what)
    for k in keys:
        if k[len("depth_net."):] in FLOAT_KEYS:  # the trainer writes 17 digits, the import repr(): same double
            same = struct.pack("<d", float(meta[k])) == struct.pack("<d", float(meta2[k]))
        else:
            same = meta[k] == meta2[k]
        if not same:
            raise AssertionError("%s: %s = '%s' became '%s'" % (what, k, meta[k], meta2[k]))
    return len(src)


def same_layout(a, b, what):
    for part in set(a) | set(b):
        if part == "train_step":
            assert a[part] == b[part], what
            continue
        x, y = a[part], b[part]
        if list(x) != list(y):
            raise AssertionError("%s: %s keys differ" % (what, part))
        for k in x:
            if x[k].dtype != y[k].dtype or x[k].shape != y[k].shape or x[k].tobytes() != y[k].tobytes():
                raise AssertionError("%s: %s[%s] differs" % (what, part, k))


def check_invariants(sd, what):
    """Structure the reference's strict load_state_dict needs, checked on the numpy dicts."""
    for k, v in sd.items():
        assert k.startswith("module."), (what, k)
        if k.endswith(".conv_depthwise.weight"):
            base = k[:-len("conv_depthwise.weight")]
            assert sd[base + "conv.0.weight"] is v and sd[base + "conv.1.weight"] is sd[base + "conv_pointwise.weight"], k
        if k.endswith(".batch_norm.running_var"):
            n = sd[k[:-len("running_var")] + "num_batches_tracked"]
            assert n.dtype == np.int64 and n.shape == (), k
        if v.ndim == 4 and ".conv_depthwise." in k:
            assert v.shape[1] == 1, (k, v.shape)  # OIHW depthwise: [C][1][KH][KW]


# ---------------------------------------------------------------------------------------------------
# Writing


def to_torch(sd):
    import torch
    memo, out = {}, collections.OrderedDict()
    for k, v in sd.items():
        if id(v) not in memo:  # aliases share one tensor, as the reference's state_dict() shares storage
            memo[id(v)] = torch.from_numpy(np.array(v))
        out[k] = memo[id(v)]
    return out


def save_pth(path, ck, legacy=False):
    import torch
    obj = {k: (to_torch(v) if isinstance(v, dict) else v) for k, v in ck.items()}
    tmp = "%s.tmp%d" % (path, os.getpid())
    if legacy:
        torch.save(obj, tmp, _use_new_zipfile_serialization=False)
    else:
        torch.save(obj, tmp)
    os.replace(tmp, path)


def export(checkpoint, output_dir, step=None, legacy=False):
    meta, tensors = imp.read_mondi(checkpoint)
    cfg, kw, ck, pk, step = to_reference(meta, tensors, checkpoint, step)
    # The result converted back with the import script must give the same tensors (with torch present the
    # import also checks every name and shape against tools/torch_models.py).
    meta2, tensors2 = back_to_mondi(cfg, ck, pk, step, torch_shapes=True)
    meta_chk = dict(meta, step=str(step))
    compare(meta_chk, tensors, meta2, tensors2, checkpoint)
    os.makedirs(output_dir, exist_ok=True)
    written = []
    path = os.path.join(output_dir, "depth_model-%d.pth" % step)
    save_pth(path, ck, legacy)
    written.append(path)
    if pk is not None:
        path = os.path.join(output_dir, "pose_model-%d.pth" % step)
        save_pth(path, pk, legacy)
        written.append(path)
    repo = "alexklwong/mondi-python src/run_mondi.py" if cfg["name"] == "student" else \
        "alexklwong/calibrated-backprojection-network src/run_kbnet.py"
    print("wrote %s" % ", ".join(written))
    print("%s flags: %s" % (repo, reference_flags(kw)))
    return written


# ---------------------------------------------------------------------------------------------------
# Round-trip self-test (numpy only)


def model_listing(mondi_bin, model):
    """(params [(name, HWIO shape, is_buffer)], config {key: value}) from `mondi model-info`."""
    out = subprocess.run([mondi_bin, "model-info", "--model", model, "--list_params", "--config"],
                         check=True, stdout=subprocess.PIPE, universal_newlines=True).stdout
    params, cfg = [], {}
    for line in out.splitlines():
        m = re.match(r"^\s+(\S+)\s+\[([0-9,]+)\]\s*(\(buffer\))?\s*$", line)
        if m:
            params.append((m.group(1), tuple(int(x) for x in m.group(2).split(",")), bool(m.group(3))))
            continue
        m = re.match(r"^\s+([a-z0-9_]+)=(.*)$", line)
        if m:
            cfg[m.group(1)] = m.group(2).strip()
    if not params:
        raise SystemExit("%s model-info --model %s listed no parameters" % (mondi_bin, model))
    return params, cfg


def synthetic_values(params, prefix, rng):
    out = []
    for name, shape, _ in params:
        if name.endswith("running_var"):
            a = rng.uniform(0.5, 1.5, shape)
        elif name.endswith("batch_norm.weight"):
            a = 1 + 0.1 * rng.standard_normal(shape)
        elif len(shape) == 1:
            a = 0.1 * rng.standard_normal(shape)
        else:
            a = rng.standard_normal(shape) * np.sqrt(2.0 / (shape[0] * shape[1] * shape[2]))  # He, HWIO fan-in
        out.append((prefix + name, a.astype(np.float32)))
    return out


def make_checkpoint(path, mondi_bin, model, with_pose, seed, step):
    params, cfg = model_listing(mondi_bin, model)
    cfg["reference_intrinsics_bug"] = "1"  # the reference's behaviour; `mondi train --reference_intrinsics_bug`
    rng = np.random.default_rng(seed)
    tensors = synthetic_values(params, "depth.", rng)
    meta = {"format": "mondi-train", "step": str(step), "seed": str(seed), "adam_depth.steps": str(step)}
    meta.update({"depth_net." + k: v for k, v in cfg.items()})
    if with_pose:
        pose_params, _ = model_listing(mondi_bin, "posenet")
        tensors += synthetic_values(pose_params, "pose.", rng)
        meta["adam_pose.steps"] = str(step)
    n = sum(a.size for name, a in tensors if name.startswith("depth."))
    tensors += [("adam_depth.m", np.zeros(n, np.float32)), ("adam_depth.v", np.zeros(n, np.float32)),
                ("stats.depth_bin_wins", np.zeros((4, 3), np.float64))]  # as train/trainer_checkpoint.cpp
    imp.write_mondi(path, meta, tensors)
    return path


def roundtrip_selftest(out_dir, mondi_bin):
    os.makedirs(out_dir, exist_ok=True)
    cases = [("student", True, 3, 1234), ("kbnet", False, 4, 77)]
    for model, with_pose, seed, step in cases:
        path = make_checkpoint(os.path.join(out_dir, model + ".mondi"), mondi_bin, model, with_pose, seed, step)
        meta, tensors = imp.read_mondi(path)
        cfg, kw, ck, pk, step = to_reference(meta, tensors, path)
        assert (pk is not None) == with_pose
        for d in [ck] + ([pk] if pk is not None else []):
            for part, sd in d.items():
                if part != "train_step":
                    check_invariants(sd, "%s %s" % (model, part))
        n_alias = sum(k.endswith(".conv.0.weight") for k in ck["encoder_state_dict"])
        n_bn = sum(k.endswith("num_batches_tracked") for d in ([pk] if pk else []) for sd in d.values()
                   if isinstance(sd, dict) for k in sd)
        meta2, tensors2 = back_to_mondi(cfg, ck, pk, step, torch_shapes=False)  # numpy only, even with torch
        back = os.path.join(out_dir, model + "-roundtrip.mondi")
        imp.write_mondi(back, meta2, tensors2)
        meta2, tensors2 = imp.read_mondi(back)
        n = compare(meta, tensors, meta2, tensors2, model)
        # The re-imported (format=mondi-import) checkpoint exports to the same reference layout.
        _, _, ck2, pk2, _ = to_reference(meta2, tensors2, back)
        same_layout(ck, ck2, model + " depth re-export")
        if pk is not None:
            same_layout(pk, pk2, model + " pose re-export")
        print("%s: %d tensors bit-identical after mondi -> reference -> mondi (%d depthwise-separable aliases in "
              "the encoder, %d num_batches_tracked in the pose net); flags: %s"
              % (model, n, n_alias, n_bn, reference_flags(kw)))
    # A configuration the reference cannot build is refused.
    meta, tensors = imp.read_mondi(os.path.join(out_dir, "kbnet.mondi"))
    for key, value in [("depth_net.reference_intrinsics_bug", "0"), ("depth_net.leaky_slope", "0.1"),
                       ("depth_net.convs_per_level", "1,1,1,2,2"), ("depth_net.fused_filters", "48,96,192,384,256")]:
        try:
            to_reference(dict(meta, **{key: value}), tensors, "x")
        except Refused:
            continue
        raise AssertionError("%s=%s was not refused" % (key, value))
    assert "torch" not in sys.modules, "the round trip must not need torch"
    print("roundtrip selftest ok: %s" % out_dir)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", help=".mondi checkpoint to export")
    ap.add_argument("--output_dir", help="folder for depth_model-<step>.pth [and pose_model-<step>.pth]")
    ap.add_argument("--step", type=int, help="step in the file names and train_step (default: the checkpoint's)")
    ap.add_argument("--legacy_serialization", action="store_true",
                    help="torch's pre-1.6 file format (for torch < 1.6, e.g. the KBNet README's torch 1.3)")
    ap.add_argument("--roundtrip_selftest", metavar="OUT_DIR")
    ap.add_argument("--mondi_bin", default="build/mondi", help="with --roundtrip_selftest: the mondi binary")
    a = ap.parse_args()
    try:
        if a.roundtrip_selftest:
            return roundtrip_selftest(a.roundtrip_selftest, a.mondi_bin)
        if not a.checkpoint or not a.output_dir:
            ap.error("--checkpoint and --output_dir are required")
        export(a.checkpoint, a.output_dir, a.step, a.legacy_serialization)
    except Refused as e:
        print("error: %s" % e, file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
