#!/usr/bin/python3
"""Times the decoder's up convolutions of bench_conv_upsampled.cpp in PyTorch: nearest 2x upsampling
then a 3x3 conv with fused leaky ReLU as the reference decoder writes it (interpolate, conv2d,
leaky_relu), forward alone and forward + backward, batch 1, channels-last, 2 threads.

  torch_conv_upsampled.py [--min-time S]      one CSV line per row: name,wall_s,cpu_s

Times are the median over repetitions of one call; cpu_s is process CPU time (all threads). The names
match bench_conv_upsampled's rows. Run it once with glibc's default allocator (as a user gets PyTorch)
and once with GLIBC_TUNABLES=glibc.malloc.hugetlb=1:glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=68719476736
(PyTorch keeping its memory, its best), and say which is which.
"""
import argparse
import statistics
import time

# Input (h, w, Cin, Cout) of deconv4 ... deconv0 at a 448x576 crop, as bench_conv_upsampled.cpp.
SHAPES = [(14, 18, 512, 256), (28, 36, 256, 128), (56, 72, 128, 128), (112, 144, 128, 64), (224, 288, 64, 12)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--min-time", type=float, default=1.0, help="seconds of repetitions per row (default 1)")
    a = ap.parse_args()
    import torch
    import torch.nn.functional as F
    torch.set_num_threads(2)
    torch.manual_seed(0)
    cl = torch.channels_last
    print("name,wall_s,cpu_s")
    for h, w, cin, cout in SHAPES:
        x0 = torch.rand(1, cin, h, w).to(memory_format=cl)
        wt0 = ((torch.rand(cout, cin, 3, 3) - 0.5) * 0.2).to(memory_format=cl)
        gy = torch.rand(1, cout, 2 * h, 2 * w).to(memory_format=cl)
        shape = f"{h}x{w}_{cin}-{cout}"

        def fwd():
            with torch.no_grad():
                F.leaky_relu(F.conv2d(F.interpolate(x0, scale_factor=2, mode="nearest"), wt0, padding=1), 0.2)

        def fwd_bwd():
            x = x0.detach().requires_grad_(True)
            wt = wt0.detach().requires_grad_(True)
            y = F.leaky_relu(F.conv2d(F.interpolate(x, scale_factor=2, mode="nearest"), wt, padding=1), 0.2)
            y.backward(gy)

        for name, fn in (("fwd", fwd), ("fwd_bwd", fwd_bwd)):
            fn()
            walls, cpus = [], []
            t_end = time.perf_counter() + a.min_time
            while time.perf_counter() < t_end or len(walls) < 3:
                t0, c0 = time.perf_counter(), time.process_time()
                fn()
                walls.append(time.perf_counter() - t0)
                cpus.append(time.process_time() - c0)
            print(f"{name}/torch/{shape},{statistics.median(walls):.6f},{statistics.median(cpus):.6f}", flush=True)


if __name__ == "__main__":
    main()
