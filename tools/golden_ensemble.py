#!/usr/bin/python3
"""Golden fixtures for teacher selection, the monitor and the loss composition, computed by the released
reference code itself: MonitoredDistillationModel.compute_loss of alexklwong/mondi-python (src/
mondi_model.py) and the helpers of its src/loss_utils.py, imported from a checkout given on the command
line (nothing of it is copied). The script only builds inputs, calls compute_loss and records what it
computed; it does no selection or loss arithmetic of its own.

  /usr/bin/python3 tools/golden_ensemble.py --reference_checkout REF [--out tests/fixtures/ensemble]

compute_loss reads nothing from `self`, so it runs on object.__new__(MonitoredDistillationModel) (no
networks are built). Its intermediates are its local variables when it returns (read with sys.setprofile)
plus the outputs of loss_utils.aggregate_teacher_output, wrapped to keep a copy of the distilled depth
before the in-place 0.3 m overwrite. torch runs in float64 (set_default_dtype), so the fixtures hold the
reference's arithmetic without float32 rounding; every input is a float32 value, stored as float32, so
both sides start from the same numbers. Maps are stored as float32 (their tolerances in
tests/test_ensemble_oracle.cpp are far above that rounding), β and the loss terms as float64.
tests/fixtures/ensemble/README.md lists the files and the cases.
"""
import argparse
import os
import random
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from check_torch_export import import_reference  # noqa: E402  (puts REF/src on sys.path, stubs torchvision)

N, H, W = 2, 8, 12
NEAR_TIE_REL = 1e-4  # two smallest E_i closer than this (relative, but not equal): either index may win

# name, method, stereo, temporal in loss, temporal in selection, M, α, λ, w_md, w_co, w_st, w_sm, w_sz,
# w_stereo, w_monocular, ℓ_md functions, teacher variant
CASES = [
    # VOID from epoch 10: t-1 and t+1 (given poses) select; the released VOID weights.
    ("temporal", "mondi", 0, 1, 1, 3, 1.0, 0.1, 1.0, 0.15, 0.85, 0.0, 0.0, 1.0, 1.0, "l1", "plain"),
    # KITTI before epoch 10: the stereo view alone selects, all three views enter the loss; α = 0.001.
    ("stereo", "mondi", 1, 1, 0, 3, 0.001, 0.1, 1.0, 0.15, 0.85, 0.0, 0.0, 1.0, 1.0, "l1", "plain"),
    # Minimum over three views, a large λ (1 − Q far from 0), view weights, every term on, three ℓ_md forms.
    ("all_views", "mondi", 1, 1, 1, 3, 1.0, 2.0, 1.0, 0.15, 0.85, 0.1, 0.2, 0.6, 1.3, "l1,l2,smoothl1", "plain"),
    # Teachers 1 and 2 identical: exact ties between them; λ = 0 (Q = 1[d̄ > 0], unsupervised weight 1).
    ("tie", "mondi", 0, 1, 1, 3, 1.0, 0.0, 1.0, 0.15, 0.85, 0.0, 0.0, 1.0, 1.0, "l1", "tie"),
    # α = 0: β = 0, every E_i = 0, teacher 0 everywhere, Q = 1 and 1 − Q = 0.
    ("alpha0", "mondi", 0, 1, 1, 3, 0.0, 0.1, 1.0, 0.15, 0.85, 0.0, 0.0, 1.0, 1.0, "l1", "plain"),
    # α = 1e6: 1 − exp(−α Z_i) rounds to 1 for every teacher, i.e. selection without β.
    ("no_beta", "mondi", 1, 1, 1, 3, 1e6, 0.1, 1.0, 0.15, 0.85, 0.0, 0.0, 1.0, 1.0, "l1", "plain"),
    # VOID before epoch 10: no view selects, one random teacher, E = 0.05.
    ("warmup", "mondi", 0, 1, 0, 3, 1.0, 0.1, 1.0, 0.15, 0.85, 0.0, 0.0, 1.0, 1.0, "l1", "plain"),
    # Stale validity (v = 1 where z = 0) and teachers with zero / < 0.3 m depth: d̄ = 0 there, Q = 0; ℓ_sz on.
    # With the stereo view, a zero teacher depth is an infinite disparity (sampled at column 0).
    ("stale_validity", "mondi", 1, 1, 1, 3, 1.0, 0.1, 1.0, 0.15, 0.85, 0.0, 0.2, 1.0, 1.0, "l1", "stale"),
    # Baselines (λ = 0 asserted by the reference): per-pixel mean, lower median of four teachers.
    ("mean", "mean", 1, 1, 0, 3, 1.0, 0.0, 1.0, 0.15, 0.85, 0.0, 0.0, 1.0, 1.0, "l1", "plain"),
    ("median", "median", 1, 1, 0, 4, 1.0, 0.0, 1.0, 0.15, 0.85, 0.0, 0.0, 1.0, 1.0, "l1", "plain"),
]
FIELDS = ("name method stereo temporal_loss temporal_select M alpha lambda w_ensemble_depth w_color w_structure "
          "w_smoothness w_sparse_depth w_stereo w_monocular loss_funcs inputs")


def f32(a):
    return np.ascontiguousarray(a, dtype=np.float32)


def rodrigues(r, t):
    """4x4 [R t; 0 1] from an axis-angle vector (input construction only)."""
    th = np.linalg.norm(r)
    a = r / th
    ax = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    R = np.cos(th) * np.eye(3) + (1 - np.cos(th)) * np.outer(a, a) + np.sin(th) * ax
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def make_inputs():
    """Deterministic float32 inputs, NHWC. Depths: a slanted plane of 1.5-3 m; teachers are it with ±15 %
    per-pixel noise; the student's depth with ±10 %; eight sparse points per image on the plane with
    ±25 % noise, so some lie within 0.3 m of the distilled depth and some do not."""
    rng = np.random.default_rng(20240611)
    v, u = np.meshgrid(np.arange(H), np.arange(W), indexing="ij")
    img = {}
    for k in ("image0", "image1", "image2", "image3"):
        smooth = 0.5 + 0.25 * np.sin(0.9 * u[None, :, :, None] + 0.7 * v[None, :, :, None] +
                                     np.arange(3)[None, None, None, :] + rng.uniform(0, 6, (N, 1, 1, 1)))
        img[k] = f32(np.clip(smooth + rng.uniform(-0.2, 0.2, (N, H, W, 3)), 0.02, 0.98))
    base = np.stack([1.5 + 0.08 * u + 0.05 * v, 3.0 - 0.06 * u + 0.04 * v], 0)[..., None]  # [N,H,W,1]
    K = f32([[[9.0, 0.0, 5.6], [0.0, 8.5, 3.4], [0.0, 0.0, 1.0]],
             [[9.5, 0.1, 5.4], [0.0, 9.0, 3.7], [0.0, 0.0, 1.0]]])
    pose01 = f32(np.stack([rodrigues(np.array([0.02, -0.03, 0.01]), [0.25, -0.05, 0.04]),
                           rodrigues(np.array([-0.01, 0.04, -0.02]), [-0.2, 0.06, -0.05])]))
    pose02 = f32(np.stack([rodrigues(np.array([-0.03, 0.02, 0.02]), [-0.3, 0.04, -0.03]),
                           rodrigues(np.array([0.02, -0.02, 0.03]), [0.22, -0.04, 0.06])]))
    fb = f32([[9.0, 0.4], [9.5, 0.35]])  # [focal, baseline]: 1-2.5 px of disparity
    teachers = f32(base[None] * (1 + rng.uniform(-0.15, 0.15, (4, N, H, W, 1))))  # [M=4][N][H][W][1]
    student = f32(base * (1 + rng.uniform(-0.1, 0.1, (N, H, W, 1))))
    sparse = np.zeros((N, H, W, 1), np.float32)
    for n in range(N):
        idx = rng.choice(H * W, 8, replace=False)
        sparse[n].reshape(-1)[idx] = base[n].reshape(-1)[idx] * (1 + rng.uniform(-0.25, 0.25, 8))
    return img, K, pose01, pose02, fb, teachers, student, sparse


def teacher_variant(kind, teachers, sparse, M):
    t = teachers[:M].copy()
    z = sparse.copy()
    v = (z > 0).astype(np.float32)
    if kind == "tie":
        t[2] = t[1]
    elif kind == "stale":
        # Three removed points (z = 0, v still 1): every teacher at 0.2 m (d̄ < 0.3 m -> overwritten with 0),
        # every teacher at 0 (d̄ = 0 already), and the usual depths (no overwrite); one more pixel without a
        # point where every teacher is 0.
        empty = [np.argwhere(z[n, :, :, 0] == 0) for n in range(N)]
        for n, j, d in ((0, 20, 0.2), (0, 55, 0.0), (1, 30, None)):
            y, x = empty[n][j]
            v[n, y, x, 0] = 1
            if d is not None:
                t[:, n, y, x, 0] = d
        y, x = empty[1][70]
        t[:, 1, y, x, 0] = 0
    return t, z, v


class Recorder:
    """Keeps compute_loss's locals at its return and the outputs of aggregate_teacher_output."""

    def __init__(self, compute_loss, loss_utils):
        self.code = compute_loss.__code__
        self.loss_utils = loss_utils
        self.locals = None
        self.aggregated = None
        self.original = loss_utils.aggregate_teacher_output

    def __enter__(self):
        def aggregate(*a, **kw):
            out = self.original(*a, **kw)
            self.aggregated = tuple(None if o is None else o.clone() for o in out)
            return out

        def profile(frame, event, arg):
            if event == "return" and frame.f_code is self.code:
                self.locals = dict(frame.f_locals)

        self.loss_utils.aggregate_teacher_output = aggregate
        sys.setprofile(profile)
        return self

    def __exit__(self, *exc):
        sys.setprofile(None)
        self.loss_utils.aggregate_teacher_output = self.original


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reference_checkout", required=True, help="checkout of alexklwong/mondi-python (has src/)")
    ap.add_argument("--out", default=os.path.join(HERE, "..", "tests", "fixtures", "ensemble"))
    a = ap.parse_args()
    if not os.path.isfile(os.path.join(a.reference_checkout, "src", "mondi_model.py")):
        raise SystemExit("%s: no src/mondi_model.py (expected a checkout of alexklwong/mondi-python)"
                         % a.reference_checkout)
    import_reference(a.reference_checkout)
    import torch
    import loss_utils
    import mondi_model

    torch.set_default_dtype(torch.float64)
    os.makedirs(a.out, exist_ok=True)
    model = object.__new__(mondi_model.MonitoredDistillationModel)

    def save(name, arr, dtype=np.float32):
        np.save(os.path.join(a.out, name + ".npy"), np.ascontiguousarray(arr, dtype=dtype))

    def nchw(x):  # NHWC numpy -> NCHW float64 torch
        return torch.from_numpy(np.ascontiguousarray(x.transpose(0, 3, 1, 2))).double()

    def nhwc(t):
        return t.detach().permute(0, 2, 3, 1).numpy()

    img, K, pose01, pose02, fb, teachers, student, sparse = make_inputs()
    for k, x in img.items():
        save("input_" + k, x)
    save("input_K", K)
    save("input_pose01", pose01)
    save("input_pose02", pose02)
    save("input_fb", fb)
    save("input_student", student)
    save("input_teachers", teachers)  # the first M are a case's teachers unless it has <case>_teachers
    save("input_sparse", sparse)
    save("input_validity", sparse > 0, np.uint8)

    lines = ["# " + FIELDS]
    for (name, method, stereo, t_loss, t_sel, M, alpha, lam, w_md, w_co, w_st, w_sm, w_sz, w_s, w_m, funcs,
         variant) in CASES:
        t, z, v = teacher_variant(variant, teachers, sparse, M)
        if variant != "plain":
            save(name + "_teachers", t)
            save(name + "_sparse", z)
            save(name + "_validity", v, np.uint8)
        kw = dict(output_depth0=nchw(student), sparse_depth0=nchw(z), validity_map0=nchw(v),
                  teacher_output0=torch.cat([nchw(t[i]) for i in range(M)], 1),
                  image0=nchw(img["image0"]), intrinsics0=torch.from_numpy(K).double(),
                  w_stereo=w_s, w_monocular=w_m, w_color=w_co, w_structure=w_st, w_sparse_depth=w_sz,
                  w_ensemble_depth=w_md, w_ensemble_temperature=lam, w_sparse_select_ensemble=alpha,
                  sparse_select_dilate_kernel_size=3, w_smoothness=w_sm, use_pose_for_ensemble=bool(t_sel),
                  ensemble_method=method)
        if t_loss:
            kw.update(image1=nchw(img["image1"]), image2=nchw(img["image2"]),
                      pose0to1=torch.from_numpy(pose01).double(), pose0to2=torch.from_numpy(pose02).double())
        if stereo:
            kw.update(image3=nchw(img["image3"]), focal_length_baseline0=torch.from_numpy(fb).double())
        losses = []
        for fn in funcs.split(","):
            random.seed(7)
            with Recorder(mondi_model.MonitoredDistillationModel.compute_loss, loss_utils) as rec:
                loss, info, _ = model.compute_loss(loss_func_ensemble_depth=fn, **kw)
            L = rec.locals
            losses.append([float(info[k]) for k in ("loss_ensemble_depth", "loss_color", "loss_structure",
                                                    "loss_smoothness", "loss_sparse_depth", "loss")])
            assert abs(losses[-1][5] - float(loss)) == 0
        save(name + "_loss", np.array(losses), np.float64)  # rows: funcs; md, co, st, sm, sz, total

        distilled = nhwc(L["teacher_output0"])
        Q, U = nhwc(L["w_adaptive_ensemble"]), nhwc(L["w_adaptive_unsupervised"])
        save(name + "_distilled", distilled)
        save(name + "_monitor", Q)
        save(name + "_unsup_weight", U)
        if method == "mondi":
            pre, _, idx = rec.aggregated
            save(name + "_distilled_pre_overwrite", nhwc(pre))
            save(name + "_error", nhwc(L["teacher_output_loss"]))
            over = (nhwc(pre) != distilled)
            assert over.any() and (v > 0)[~over].any(), name + ": overwrite not exercised both ways"
            if idx is None:  # warm-up: which teacher the reference drew
                r = [i for i in range(M) if np.array_equal(nhwc(pre), t[i].astype(np.float64))]
                assert len(r) == 1
                save(name + "_warmup_teacher", np.array(r), np.int32)
            else:
                save(name + "_winner", nhwc(idx), np.uint8)
                views = L["lossesxto0_ensemble"]  # [view][teacher] N x 1 x H x W, views: stereo, t-1, t+1
                save(name + "_view_residual", np.stack([np.stack([nhwc(p) for p in vw]) for vw in views]))
                beta_map = L["sparse_select_ensemble_error"]  # N x M x H x W, constant over H x W
                beta = beta_map[:, :, 0, 0]
                assert torch.equal(beta_map, beta[:, :, None, None].expand_as(beta_map))
                save(name + "_beta", beta.numpy(), np.float64)
                Ei = np.stack([nhwc(e) for e in L["losses_ensemble"]])  # E_i = β_i P_i, [M][N][H][W][1]
                s = np.sort(Ei, axis=0)
                gap = s[1] - s[0]
                near = (gap > 0) & (gap <= NEAR_TIE_REL * s[0])
                save(name + "_near_tie", near, np.uint8)
                print(f"  {name}: {int(near.sum())} near-tie pixels, {int((gap == 0).sum())} exact ties")
        lines.append(" ".join(str(x) for x in (name, method, stereo, t_loss, t_sel, M, repr(alpha), repr(lam), w_md,
                                               w_co, w_st, w_sm, w_sz, w_s, w_m, funcs, variant)))
    with open(os.path.join(a.out, "cases.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    size = sum(os.path.getsize(os.path.join(a.out, f)) for f in os.listdir(a.out))
    print(f"wrote {len(CASES)} cases to {os.path.normpath(a.out)} ({size} bytes, torch {torch.__version__})")


if __name__ == "__main__":
    main()
