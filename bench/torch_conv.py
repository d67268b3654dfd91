#!/usr/bin/python3
"""Times the convolution shapes of bench_conv.cpp in PyTorch (channels-last, 2 threads).

  torch_conv.py [--min-time S] > torch.csv        one CSV line per pass: name,wall_s,cpu_s,gflop
  torch_conv.py --table mondi.json torch_default.csv torch_tuned.csv
                                                   prints the comparison table (run_conv_bench.sh)

Times are the median over repetitions of one call; cpu_s is process CPU time (all threads), the
measure that stays meaningful on a shared machine. The cases are those of bench_conv.cpp:
the kBench list of tests/cases/conv_cases.h.
"""
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
from case_list import conv_cases  # noqa: E402

# The kBench cases of tests/cases/conv_cases.h, as bench_conv.cpp runs them:
# name: (H, W, Cin, Cout, k, stride, groups) — padding k // 2, batch N
_BENCH = conv_cases("kBench")
N = _BENCH[0]["N"]
assert all(c["N"] == N and c["KH"] == c["KW"] and c["pad"] == c["KH"] // 2 for c in _BENCH)
CASES = {c["name"]: (c["H"], c["W"], c["Cin"], c["Cout"], c["KH"], c["stride"], c["groups"]) for c in _BENCH}
PASSES = ["fwd", "bwd_data", "bwd_weights"]


def gflop(h, w, cin, cout, k, s, g):
    p = k // 2
    ho, wo = (h + 2 * p - k) // s + 1, (w + 2 * p - k) // s + 1
    return 2.0 * N * ho * wo * cout * k * k * (cin // g) / 1e9


def bench(min_time):
    import torch
    torch.set_num_threads(2)
    torch.manual_seed(0)
    cl = torch.channels_last
    for name, (h, w, cin, cout, k, s, g) in CASES.items():
        p = k // 2
        x = torch.rand(N, cin, h, w).to(memory_format=cl)
        wt = (torch.rand(cout, cin // g, k, k) - 0.5).to(memory_format=cl)
        with torch.no_grad():
            y = torch.nn.functional.conv2d(x, wt, stride=s, padding=p, groups=g)
        gy = torch.rand_like(y).contiguous(memory_format=cl)
        fns = {
            "fwd": lambda: torch.nn.functional.conv2d(x, wt, stride=s, padding=p, groups=g),
            "bwd_data": lambda: torch.ops.aten.convolution_backward(
                gy, x, wt, None, [s, s], [p, p], [1, 1], False, [0, 0], g, [True, False, False]),
            "bwd_weights": lambda: torch.ops.aten.convolution_backward(
                gy, x, wt, None, [s, s], [p, p], [1, 1], False, [0, 0], g, [False, True, False]),
        }
        for pas in PASSES:
            fn = fns[pas]
            with torch.no_grad():
                fn()
                walls, cpus = [], []
                t_end = time.perf_counter() + min_time
                while len(walls) < 3 or time.perf_counter() < t_end:
                    w0, c0 = time.perf_counter(), time.process_time()
                    out = fn()
                    walls.append(time.perf_counter() - w0)
                    cpus.append(time.process_time() - c0)
                    del out
            print(f"{pas}/{name},{statistics.median(walls):.6f},{statistics.median(cpus):.6f},"
                  f"{gflop(h, w, cin, cout, k, s, g):.6f}", flush=True)


def read_csv(path):
    out = {}
    for line in open(path):
        name, wall, cpu, gf = line.strip().split(",")
        out[name] = (float(wall), float(cpu), float(gf))
    return out


def table(mondi_json, default_csv, tuned_csv):
    runs = json.load(open(mondi_json))["benchmarks"]
    mondi = {}
    for r in runs:
        if r.get("run_type") == "aggregate" and r.get("aggregate_name") != "median":
            continue
        name = r["run_name"].replace("/process_time", "")
        mondi[name] = r  # the median aggregate, or the only run
    tdef, ttun = read_csv(default_csv), read_csv(tuned_csv)
    print("GFLOP/s: per CPU-second (process CPU time over both threads = per core) and wall clock; "
          "pct = per-core GFLOP/s / per-core FMA peak")
    print("ratio = mondi / torch on CPU time (>1: mondi faster)")
    hdr = (f"{'pass/shape':44s} {'mondi':>7s} {'wall':>7s} {'pct':>5s} | {'torch':>7s} {'wall':>7s} {'ratio':>6s} | "
           f"{'torchT':>7s} {'wall':>7s} {'ratio':>6s}")
    print(hdr)
    print("-" * len(hdr))
    for name in [f"{p}/{c}" for c in CASES for p in PASSES]:
        if name not in mondi:
            continue
        r = mondi[name]
        gf_cpu, gf_wall, pct = r["GFLOPS"], r["GFLOPS_wall"], r["pct_peak"]
        row = f"{name:44s} {gf_cpu:7.1f} {gf_wall:7.1f} {pct:5.0f} |"
        for t in (tdef, ttun):
            if name in t:
                wall, cpu, gf = t[name]
                tc, tw = (gf / cpu if cpu > 0 else float("nan")), gf / wall  # cpu_s covers both threads
                row += f" {tc:7.1f} {tw:7.1f} {gf_cpu / tc:6.2f} |"
            else:
                row += f" {'-':>7s} {'-':>7s} {'-':>6s} |"
        print(row)


if __name__ == "__main__":
    if len(sys.argv) >= 2 and sys.argv[1] == "--table":
        table(*sys.argv[2:5])
    else:
        mt = float(sys.argv[2]) if len(sys.argv) >= 3 and sys.argv[1] == "--min-time" else 1.0
        bench(mt)
