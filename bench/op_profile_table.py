#!/usr/bin/python3
"""Prints the op profile that `mondi train --profile` writes (op_profile.csv) as a markdown table by op class.

  bench/op_profile_table.py RUN/op_profile.csv [--from_step 2] [--peak_gflops P] [--by_op | --by_shape]

Rows are wall seconds per step, averaged over the steps from --from_step on (the first step also faults
its memory in, so it is left out by default). Every op's time is exclusive: a kernel timed inside an op
is not counted again in the op, so the rows add up to the step time. With --peak_gflops (the FMA peak of
all the cores the run used, e.g. from bench_conv) the convolution rows also show their share of it.
--by_op prints one row per op and phase, --by_shape one per op, phase and shape (a convolution's layer
shape, "NxHxW Cin>Cout s<stride>", e.g. "1x448x576 64>12 s1", or "Nxhxw Cin>Cout up2" for a conv of a 2x
upsampling, given by its input), so the slow layers of a class can be found.
bench/time_train_step.sh --profile runs a training step and prints this table.
"""
import argparse
import collections
import csv
import re
import sys

# (class, pattern on "op/phase"); the first match wins.
CLASSES = [
    ("3x3 conv forward", r"^conv3x3\.forward/"),
    ("3x3 conv backward-data", r"^conv3x3\.backward_data/"),
    ("3x3 conv backward-weights", r"^conv3x3\.backward_weights/"),
    ("3x3 conv of a 2x upsampling, forward", r"^conv3x3_up2\.forward/"),
    ("3x3 conv of a 2x upsampling, backward-data", r"^conv3x3_up2\.backward_data/"),
    ("3x3 conv of a 2x upsampling, backward-weights", r"^conv3x3_up2\.backward_weights/"),
    ("1x1 conv forward", r"^conv1x1\.forward/"),
    ("1x1 conv backward-data", r"^conv1x1\.backward_data/"),
    ("1x1 conv backward-weights", r"^conv1x1\.backward_weights/"),
    ("k x k conv (7x7, 5x5), all passes", r"^conv_kxk\."),
    ("depthwise conv, all passes", r"^depthwise\."),
    ("conv backward: activation mask", r"^conv2d"),
    ("grid sample (warps)", r"^grid_sample/"),
    ("SSIM", r"^ssim_residual/"),
    ("colour, smoothness, sparse L1", r"^(color_l1|smoothness_loss|sparse_l1_loss)/"),
    ("S2D pools, max pools", r"^(min_nonzero_pool|max_pool_stride1|max_pool2d)/"),
    ("batch norm", r"^batch_norm(_train)?/"),
    ("concat, resize, slices (and remakes)", r"^(concat|resize_nearest|slice|reshape)"),
    ("reprojection, backprojection, poses", r"^(reproject_coords|stereo_coords|backproject|pose_from_axis_angle)/"),
    ("element-wise, activations, reductions", r"^(add|sub|mul|div|abs|exp|log|sqrt|square|add_scalar|mul_scalar|clamp|relu|leaky_relu|sigmoid|sum|mean|sum_axes|mean_axes)/"),
    ("teacher selection, monitor (own code)", r"^teacher_selection/"),
    ("gradient tree sums, zero_grad", r"^(gradient_tree_sum|zero_grad)/"),
    ("Adam", r"^adam/"),
    ("step statistics, summaries", r"^step_statistics/"),
    ("waiting for the loader", r"^loader_wait/"),
    ("outside every scope", r"^untimed/"),
]


def classify(key):
    for name, pat in CLASSES:
        if re.search(pat, key):
            return name
    return "other ops"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", help="op_profile.csv of a `mondi train --profile` run")
    ap.add_argument("--from_step", type=int, default=2, help="first step counted (default 2)")
    ap.add_argument("--peak_gflops", type=float, default=0.0, help="FMA peak of the cores the run used, GFLOP/s")
    ap.add_argument("--by_op", action="store_true", help="one row per op and phase instead of per class")
    ap.add_argument("--by_shape", action="store_true", help="one row per op, phase and convolution shape")
    a = ap.parse_args()
    if a.by_op and a.by_shape:
        sys.exit("op_profile_table.py: --by_op and --by_shape exclude each other")
    seconds, gflop = collections.defaultdict(float), collections.defaultdict(float)
    steps = set()
    try:
        with open(a.csv, newline="") as f:
            for r in csv.DictReader(f):
                step = int(r["step"])
                if step < a.from_step:
                    continue
                steps.add(step)
                key = r["op"] + "/" + r["phase"]
                shape = r.get("shape") or ""  # absent in files written before the column existed
                k = key if a.by_op else (key + " " + shape).strip() if a.by_shape else classify(key)
                seconds[k] += float(r["seconds"])
                gflop[k] += float(r["gflop"])
    except (OSError, KeyError, ValueError) as e:
        sys.exit(f"op_profile_table.py: {a.csv}: {e}")
    if not steps:
        sys.exit(f"op_profile_table.py: {a.csv}: no step from {a.from_step} on")
    n = len(steps)
    total = sum(seconds.values()) / n
    peak = " | % of peak" if a.peak_gflops > 0 else ""
    print(f"steps {min(steps)}..{max(steps)} ({n}), {total:.3f} s per step\n")
    print(f"| {'op / phase shape' if a.by_shape else 'op / phase' if a.by_op else 'op class'} | s per step | share | GFLOP/s{peak} |")
    print("|---|---:|---:|---:|" + ("---:|" if peak else ""))
    for k in sorted(seconds, key=lambda k: -seconds[k]):
        s = seconds[k] / n
        rate = gflop[k] / seconds[k] if gflop[k] > 0 and seconds[k] > 0 else 0.0
        rate_s = f"{rate:.0f}" if rate else ""
        pct = f" | {100 * rate / a.peak_gflops:.0f}%" if peak and rate else (" | " if peak else "")
        print(f"| {k} | {s:.3f} | {100 * s / total:.1f}% | {rate_s}{pct} |")


if __name__ == "__main__":
    main()
