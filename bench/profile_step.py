#!/usr/bin/python3
"""Groups a `perf record -g` profile of training steps into op classes and prints a markdown table.

  perf script -i perf.data | bench/profile_step.py --frequency F --steps S

Each sample is charged to the first frame, from the leaf up, that belongs to an op class below (so a
memcpy inside a concatenation counts as concatenation, a micro-kernel inside the backward-weights pass as
backward-weights). Samples whose leaf is in the OS kernel count as "kernel (page faults, syscalls)",
those in libgomp as "OpenMP waits". With the sampling frequency F (perf record -F, samples per CPU-second)
and the number S of profiled steps the table also shows CPU seconds per step.
bench/time_train_step.sh --perf records steps 2..N of a run and prints this table.
"""
import argparse
import collections
import re
import sys

# (class, regular expression on the symbol). Order matters: the first class whose pattern matches a
# frame wins, and frames are walked from the leaf up.
CLASSES = [
    ("conv forward", r"conv2d_forward|conv1x1_forward"),
    ("conv backward-data", r"conv2d_backward_data"),
    ("conv backward-weights", r"conv2d_backward_weights|wgrad_|^mondi::conv2d\("),
    ("GEMM of 1x1 convs (sgemm)", r"gemm_driver|sgemm"),
    ("depthwise conv", r"depthwise"),
    ("S2D pools, min-dilation", r"pool2d_|min_dilate|maxpool|max_pool"),
    ("grid sample (warps)", r"grid_sample|image_grad|coord_grad|forward_rows"),
    ("reprojection, backprojection", r"reproject|stereo_coords|backproject|camera_coords|pose_from_axis_angle"),
    ("SSIM", r"ssim"),
    ("colour, smoothness, sparse L1", r"color_l1|smoothness|sparse_l1"),
    ("teacher selection, monitor", r"ensemble|Ensemble|select_teachers|monitor"),
    ("batch norm", r"batch_norm"),
    ("Adam", r"[Aa]dam"),
    ("gradient tree sums", r"TreeSum|fold_in_place|sum_over_samples|ProcessGroup"),
    ("concat, resize, slices", r"concat|resize|slice|pad_|copy_rows|copy_block|ops_shape"),
    ("element-wise, activations", r"unary_map|unary_backward|elementwise|leaky|relu|sigmoid|binary_|mul\b|add\b|add_into|Tensor::add_|ops_elementwise|reduce_add"),
    ("data loading, augmentation", r"data::|stbi|png|crc32|inflate|augment|Augment|BatchLoader|collate|load_npy"),
    ("allocator", r"allocator|Allocator|pool_alloc|pool_free|pool_trim|malloc|free\b|_int_malloc|_int_free"),
    ("autograd bookkeeping", r"autograd|record_op|backward\(|Tape|std::function"),
]
COMPILED = [(name, re.compile(pat)) for name, pat in CLASSES]


def classify(frames):
    if not frames:
        return "other"
    leaf_sym, leaf_dso = frames[0]
    if "kernel.kallsyms" in leaf_dso or leaf_dso.startswith("[kernel"):
        return "kernel (page faults, syscalls)"
    if "libgomp" in leaf_dso:
        return "OpenMP waits"
    for sym, _dso in frames:
        for name, rx in COMPILED:
            if rx.search(sym):
                return name
    return "other"


def samples(lines):
    frames = []
    in_sample = False
    for line in lines:
        if not line.strip():
            if in_sample:
                yield frames
            frames, in_sample = [], False
            continue
        if not line.startswith((" ", "\t")):
            in_sample = True
            frames = []
            continue
        m = re.match(r"\s*[0-9a-f]+\s+(.*?)\s+\((.*)\)\s*$", line)
        if m:
            sym = re.sub(r"\+0x[0-9a-f]+$", "", m.group(1))
            frames.append((sym, m.group(2)))
    if in_sample:
        yield frames


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=0, help="training steps in the profile (for CPU s per step)")
    ap.add_argument("--frequency", type=float, default=0.0, help="perf record -F: samples per CPU-second")
    args = ap.parse_args()
    counts = collections.Counter(classify(f) for f in samples(sys.stdin))
    total = sum(counts.values())
    if not total:
        sys.exit("profile_step.py: no samples on standard input (expected `perf script` output)")
    seconds = total / args.frequency if args.frequency else 0.0
    per_step = seconds / args.steps if args.steps and seconds else 0
    print("| op class | share of CPU time | CPU s per step |" if per_step else "| op class | share of CPU time |")
    print("|---|---:|---:|" if per_step else "|---|---:|")
    for name, n in counts.most_common():
        share = n / total
        if per_step:
            print(f"| {name} | {100 * share:.1f}% | {share * per_step:.2f} |")
        else:
            print(f"| {name} | {100 * share:.1f}% |")
    print(f"\n{total} samples" + (f"; {seconds:.1f} CPU s over {args.steps} steps" if per_step else ""))


if __name__ == "__main__":
    main()
