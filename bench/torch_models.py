#!/usr/bin/env python3
"""PyTorch timing of our torch definition of the student and KBNet (tools/torch_models.py) on the
inputs of bench/bench_models.cpp: batch 1, 480x640 (VOID config) and 352x1216 (KITTI config),
torch.no_grad, 2 threads, channels-last memory format. Prints the median wall time and the CPU time of
all threads (getrusage; comparable on a loaded machine) of --reps runs per model, after one warm-up.

  python3 bench/torch_models.py [--reps 5] [--threads 2] [--no_channels_last]
"""
import argparse
import resource
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
import torch_models as tm  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--no_channels_last", action="store_true")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    mf = torch.contiguous_format if a.no_channels_last else torch.channels_last
    print("torch %s, %d threads, %s" % (torch.__version__, torch.get_num_threads(), mf))
    for kitti in (False, True):
        H, W = (352, 1216) if kitti else (480, 640)
        rng = np.random.default_rng(1)
        image = torch.from_numpy(rng.random((1, 3, H, W), dtype=np.float32))
        p, far = (0.05, 80.0) if kitti else (0.005, 6.0)
        mask = rng.random((1, 1, H, W)) < p
        z = torch.from_numpy((mask * (1 + (far - 1) * rng.random((1, 1, H, W)))).astype(np.float32))
        v = (z > 0).float()
        K = torch.tensor([[[0.9 * W, 0, W / 2], [0, 0.9 * W, H / 2], [0, 0, 1]]], dtype=torch.float32)
        for name, cfg in (("student", tm.student_config), ("kbnet", tm.kbnet_config)):
            net = tm.DepthNet(cfg("kitti" if kitti else "void")).eval()
            tm.synthetic_weights(net, 0)
            net = net.to(memory_format=mf)
            x = [image.to(memory_format=mf), z.to(memory_format=mf), v.to(memory_format=mf), K]
            times, cpus = [], []
            with torch.no_grad():
                net(*x)  # warm-up
                for _ in range(a.reps):
                    r0 = resource.getrusage(resource.RUSAGE_SELF)
                    t0 = time.perf_counter()
                    net(*x)
                    times.append(time.perf_counter() - t0)
                    r1 = resource.getrusage(resource.RUSAGE_SELF)
                    cpus.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
            print("%-8s %4dx%-4d median %.3f s wall, %.3f s CPU (all threads)  (wall min %.3f, max %.3f, %d reps)" %
                  (name, H, W, float(np.median(times)), float(np.median(cpus)), min(times), max(times), a.reps))
            sys.stdout.flush()


if __name__ == "__main__":
    main()
