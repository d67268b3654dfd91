#!/usr/bin/env python3
"""Checks tools/export_torch_checkpoint.py against the released reference networks: exports a .mondi
checkpoint, loads the files with the reference's own restore_model (strict load_state_dict) into the
reference models imported from a checkout given on the command line, runs them and `mondi infer` on the
same input, and compares.

  /usr/bin/python3 tools/check_torch_export.py --reference_checkout REF --checkpoint X.mondi \
      [--mondi_bin build/mondi] [--work_dir DIR] [--tolerance 1e-4]

REF is a checkout of alexklwong/mondi-python for a student (and its PoseNet), of
alexklwong/calibrated-backprojection-network for KBNet; its src/ is put on sys.path (nothing of it is
copied). torchvision and matplotlib, which the reference modules import only for their summaries, are
replaced by empty modules when they are not installed.

Input: the model parity fixture (tests/fixtures/models: 1x64x96 image, 300 sparse points, K) quantised to
the PNG encodings `mondi infer` reads (8-bit image, uint16 depth * 256); the reference gets exactly the
decoded values (image / 255, depth / 256, validity = depth > 0). Measure: max over pixels of
|d_mondi - d_ref| / d_ref (depths are > 0), must be <= --tolerance; the absolute max |difference| in
metres is printed too.

PoseNet (when the checkpoint has pose.* tensors; the C++ engine has no command that runs it): the reference
PoseNet (encoder_type resnet18, as the reference's training builds it) on (pose_image(0), pose_image(1))
of tools/torch_models.py in training mode (batch statistics) and in eval mode (the exported running
statistics), against tools/torch_models.PoseNet loaded straight from the .mondi tensors, the oracle that
tests/test_model_parity.cpp holds the C++ PoseNet to; the 6-vector is max |difference| relative to its
largest entry, and the 4x4 pose matrices are compared too. When the pose weights are the synthetic ones
(seed 0), also against tests/fixtures/models/pose_vector.npy, the C++-checked output.
"""
import argparse
import os
import subprocess
import sys
import types

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import export_torch_checkpoint as exp  # noqa: E402
import import_torch_checkpoint as imp  # noqa: E402


def import_reference(checkout):
    src = os.path.join(os.path.abspath(checkout), "src")
    if not os.path.isfile(os.path.join(src, "networks.py")):
        raise SystemExit("%s: no src/networks.py (expected a checkout of the reference repository)" % checkout)
    for name in ("torchvision", "matplotlib"):
        try:
            __import__(name)
        except ImportError:
            sys.modules[name] = types.ModuleType(name)
            if name == "matplotlib":
                sys.modules["matplotlib.pyplot"] = types.ModuleType("matplotlib.pyplot")
                sys.modules["matplotlib"].pyplot = sys.modules["matplotlib.pyplot"]
    sys.path.insert(0, src)


def check_depth(cfg, kw, depth_pth, checkpoint, mondi_bin, work, tol):
    import torch
    img8, z16, K = imp.write_parity_inputs(work)
    out = os.path.join(work, "infer")
    subprocess.run([mondi_bin, "infer", "--checkpoint", checkpoint, "--image", os.path.join(work, "image.png"),
                    "--sparse_depth", os.path.join(work, "sparse.png"), "--intrinsics", os.path.join(work, "K.txt"),
                    "--output_dir", out, "--save_npy"], check=True, stdout=subprocess.DEVNULL)
    d_cpp = np.load(os.path.join(out, "image_depth.npy")).astype(np.float64).reshape(img8.shape[:2])
    device = torch.device("cpu")
    if cfg["name"] == "student":
        import mondi_model
        model = mondi_model.MonitoredDistillationModel(device=device, **kw)
    else:
        import kbnet_model
        model = kbnet_model.KBNetModel(device=device, **kw)
    step, _ = model.restore_model(depth_pth)
    model.eval()
    image = torch.from_numpy(img8.astype(np.float32).transpose(2, 0, 1)[None] / 255)
    z = torch.from_numpy(z16.astype(np.float32)[None, None] / 256)
    with torch.no_grad():
        d_ref = model.forward(image, z, (z > 0).float(), torch.from_numpy(K)).numpy()[0, 0].astype(np.float64)
    rel = float(np.max(np.abs(d_cpp - d_ref) / np.abs(d_ref)))
    ab = float(np.max(np.abs(d_cpp - d_ref)))
    print("depth (%s, reference %s, train_step %d): %dx%d, reference depth range [%.4f, %.4f] m; "
          "max |mondi - reference| = %.3g m, max relative %.3g (tolerance %g)"
          % (cfg["name"], type(model).__name__, step, d_ref.shape[0], d_ref.shape[1], d_ref.min(), d_ref.max(),
             ab, rel, tol))
    return rel <= tol


def check_pose(pose_pth, tensors, tol):
    import torch
    import net_utils
    import posenet_model
    import torch_models as tm
    pm = posenet_model.PoseNetModel(encoder_type="resnet18", rotation_parameterization="axis",
                                    weight_initializer="xavier_normal", activation_func="relu",
                                    device=torch.device("cpu"))
    pm.restore_model(pose_pth)
    oracle = tm.PoseNet()
    with torch.no_grad():
        sd = {n[len("pose."):]: torch.from_numpy(exp.to_oihw(np.array(a))) for n, a in tensors if n.startswith("pose.")}
        missing, unexpected = oracle.load_state_dict(sd, strict=False)
        assert not unexpected and all(k.endswith("num_batches_tracked") for k in missing), (missing, unexpected)
    synthetic = tm.PoseNet()
    tm.synthetic_weights(synthetic, 0)
    is_synthetic = all(torch.equal(p, dict(oracle.named_parameters())[n]) for n, p in synthetic.named_parameters())
    captured = {}
    pm.decoder.module.conv.register_forward_hook(lambda m, i, o: captured.__setitem__("conv", o))
    a, b = tm.nchw(tm.pose_image(0)), tm.nchw(tm.pose_image(1))
    ok = True
    for mode in ("train", "eval"):
        for net in (pm, oracle):
            getattr(net, mode)()
        with torch.no_grad():
            mat_ref = pm.forward(a, b)
            vec_ref = (0.01 * torch.mean(captured["conv"], [2, 3])).numpy().astype(np.float64)
            vec_or = oracle(a, b)
            mat_or = net_utils.pose_matrix(vec_or, rotation_parameterization="axis")
        vec_or = vec_or.numpy().astype(np.float64)
        scale = np.max(np.abs(vec_or))
        rel = float(np.max(np.abs(vec_ref - vec_or)) / scale)
        dmat = float(torch.max(torch.abs(mat_ref - mat_or)))
        line = "pose (%s mode): max |reference - torch_models| = %.3g of max |pose| %.3g (relative %.3g); " \
               "pose matrices differ by at most %.3g" % (mode, np.max(np.abs(vec_ref - vec_or)), scale, rel, dmat)
        ok = ok and rel <= tol
        if mode == "train" and is_synthetic:
            fx = np.load(os.path.join(HERE, "..", "tests", "fixtures", "models", "pose_vector.npy")).astype(np.float64)
            rel_fx = float(np.max(np.abs(vec_ref - fx)) / np.max(np.abs(fx)))
            line += "; vs the C++-checked fixture pose_vector.npy: relative %.3g" % rel_fx
            ok = ok and rel_fx <= tol
        print(line)
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference_checkout", required=True, help="checkout of the reference repository (has src/)")
    ap.add_argument("--checkpoint", required=True, help=".mondi checkpoint to export and check")
    ap.add_argument("--mondi_bin", default=os.path.join(HERE, "..", "build", "mondi"))
    ap.add_argument("--work_dir", default=None, help="folder for the exported files and inputs (default: a temporary one)")
    ap.add_argument("--tolerance", type=float, default=1e-4)
    a = ap.parse_args()
    import tempfile
    work = a.work_dir or tempfile.mkdtemp(prefix="check_torch_export-")
    os.makedirs(work, exist_ok=True)
    import_reference(a.reference_checkout)
    meta, tensors = imp.read_mondi(a.checkpoint)
    try:
        cfg, kw, _, pk, step = exp.to_reference(meta, tensors, a.checkpoint)
        written = exp.export(a.checkpoint, os.path.join(work, "exported"))
    except exp.Refused as e:
        print("error: %s" % e, file=sys.stderr)
        return 1
    ok = check_depth(cfg, kw, written[0], a.checkpoint, a.mondi_bin, work, a.tolerance)
    if pk is not None:
        ok = check_pose(written[1], tensors, a.tolerance) and ok
    print("check_torch_export: %s (files in %s)" % ("ok" if ok else "FAILED", work))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
