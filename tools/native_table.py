#!/usr/bin/env python3
"""Results store of tools/native_table.sh: one CSV row per finished run, rendered as mean ± std tables.

  native_table.py has    --results DIR --config C --ensemble E --row R --seed S
      exit 0 if the run is recorded, 1 if not
  native_table.py record --results DIR --config C --ensemble E --row R --seed S --commit X
                         --teacher_hash H --teachers T... --run RUN_DIR
      read RUN_DIR/test_eval.txt (and validation.csv, train_log.csv when present) and append to
      DIR/runs.csv, DIR/congruence.csv and DIR/validation.csv
  native_table.py render --results DIR [--config C]
      write DIR/table.md from the recorded runs: one section per configuration (or configuration C only)
  native_table.py selftest --mondi_bin BIN --work DIR
      record and render runs of `mondi eval` on a tiny synthetic set and check what was read (CTest)

Metrics are those `mondi eval` prints (mean over test images; MAE, RMSE in mm, iMAE, iRMSE in 1/km).
Only the Python standard library is used.
"""
import argparse
import csv
import math
import os
import re
import shutil
import subprocess
import sys

RUN_FIELDS = ["config", "ensemble", "row", "seed", "commit", "teacher_hash", "teachers", "n_images", "mae", "rmse",
              "imae", "irmse", "beats_all", "student_right", "steps", "train_seconds", "at_max_depth_last",
              "val_mae_first", "val_mae_mid", "val_mae_last", "val_mae_best"]
CONG_FIELDS = ["config", "ensemble", "row", "seed", "teacher", "teacher_right", "negative_flip"]
VAL_FIELDS = ["config", "ensemble", "row", "seed", "step", "mae", "rmse", "imae", "irmse"]
ROW_ORDER = ["none", "mean_no_unsup", "mean", "median", "random", "mondi_no_beta", "mondi", "mondi_full_unsup",
             "mondi_monitored"]
ROW_NAMES = {"none": "unsupervised loss only", "mean_no_unsup": "mean, no unsupervised loss", "mean": "mean",
             "median": "median", "random": "random", "mondi_no_beta": "ours without β", "mondi": "ours",
             "mondi_full_unsup": "ours, unsupervised terms at weight 1 (λ = 0)",
             "mondi_monitored": "ours, monitor acting (λ = 3·10⁴)"}
ENSEMBLES = ["unsupervised", "supervised", "heterogeneous"]
TITLE, TEST_SET = "Native-scale tables", "the held-out test rooms"  # render's defaults


def fail(msg):
    print(f"native_table.py: {msg}", file=sys.stderr)
    sys.exit(2)


def read_rows(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def append_rows(path, fields, rows):
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, lineterminator="\n")
        if new:
            w.writeheader()
        for r in rows:
            w.writerow(r)


def parse_eval(path, teachers):
    """Means and congruence from the text `mondi eval` prints."""
    try:
        text = open(path).read()
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    lines = text.splitlines()
    head = next((i for i, l in enumerate(lines) if l.startswith("prediction list")), None)
    if head is None or head + 1 >= len(lines):
        fail(f"{path}: no metrics table (is this `mondi eval` output?)")
    # The summary row: the first after the header that is not a note (such as "error maps of ...").
    row = next((l for l in lines[head + 1:] if len(l.split()) >= 6 and l.split()[-5].isdigit()), None)
    if row is None:
        fail(f"{path}: cannot read the metrics line after '{lines[head]}'")
    parts = row.split()
    out = {"n_images": parts[-5], "mae": parts[-4], "rmse": parts[-3], "imae": parts[-2], "irmse": parts[-1]}
    cong = []
    m = re.search(r"beats every teacher on ([0-9.]+)%, right on ([0-9.]+)%", text)
    if m:
        out["beats_all"], out["student_right"] = m.group(1), m.group(2)
        vs = re.findall(r"^\s+vs (.+?)\s+teacher right\s+([0-9.]+)%\s+negative flips\s+([0-9.]+)%", text, re.M)
        if len(vs) != len(teachers):
            fail(f"{path}: {len(vs)} congruence lines for {len(teachers)} teachers")
        for t, (_, right, flip) in zip(teachers, vs):
            cong.append({"teacher": t, "teacher_right": right, "negative_flip": flip})
    return out, cong


def cmd_has(a):
    for r in read_rows(os.path.join(a.results, "runs.csv")):
        if (r["config"], r["ensemble"], r["row"], r["seed"]) == (a.config, a.ensemble, a.row, str(a.seed)):
            return 0
    return 1


def cmd_record(a):
    key = {"config": a.config, "ensemble": a.ensemble, "row": a.row, "seed": str(a.seed)}
    if cmd_has(a) == 0:
        fail(f"{a.ensemble}/{a.row}/seed {a.seed} of {a.config} is already recorded")
    # Rows of one table must come from the same teacher maps.
    for r in read_rows(os.path.join(a.results, "runs.csv")):
        if r["config"] == a.config and r["ensemble"] == a.ensemble and r["teacher_hash"] != a.teacher_hash:
            fail(f"the teacher maps of ensemble '{a.ensemble}' differ from those of the recorded runs "
                 f"({a.teacher_hash} against {r['teacher_hash']}); use another --results folder")
    metrics, cong = parse_eval(os.path.join(a.run, "test_eval.txt"), a.teachers)
    row = dict.fromkeys(RUN_FIELDS, "")
    row.update(key, commit=a.commit, teacher_hash=a.teacher_hash, teachers=" ".join(a.teachers), **metrics)
    val = []
    for v in read_rows(os.path.join(a.run, "validation.csv")):
        val.append({**key, "step": v["step"], "mae": v["mae_mm"], "rmse": v["rmse_mm"], "imae": v["imae_per_km"],
                    "irmse": v["irmse_per_km"]})
    if val:
        maes = [float(v["mae"]) for v in val]
        row.update(val_mae_first=f"{maes[0]:.3f}", val_mae_mid=f"{maes[len(maes) // 2]:.3f}",
                   val_mae_last=f"{maes[-1]:.3f}", val_mae_best=f"{min(maes):.3f}")
    log = read_rows(os.path.join(a.run, "train_log.csv"))
    if log:
        row["steps"] = log[-1]["step"]
        row["train_seconds"] = f"{sum(float(r['step_seconds']) for r in log):.1f}"
        row["at_max_depth_last"] = log[-1].get("at_max_depth", "")
    # runs.csv is written last: it marks the run as done. Lines of an earlier, interrupted record of the
    # same run are dropped from the other two files first.
    for name, fields, new_rows in (("congruence.csv", CONG_FIELDS, [{**key, **c} for c in cong]),
                                   ("validation.csv", VAL_FIELDS, val)):
        path = os.path.join(a.results, name)
        old = read_rows(path)
        kept = [r for r in old if any(r[k] != v for k, v in key.items())]
        if len(kept) != len(old):
            os.remove(path)
            append_rows(path, fields, kept)
        if new_rows:
            append_rows(path, fields, new_rows)
    append_rows(os.path.join(a.results, "runs.csv"), RUN_FIELDS, [row])
    return 0


def mean_std(values):
    n = len(values)
    m = sum(values) / n
    s = math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1)) if n > 1 else float("nan")
    return m, s


def fmt(values, digits=1):
    if not values:
        return "–"
    m, s = mean_std(values)
    if len(values) == 1:
        return f"{m:.{digits}f}"
    return f"{m:.{digits}f} ± {s:.{digits}f}"


def validation_curve(val, ens):
    """Validation MAE (mean over seeds) at every validated step, one line per row."""
    rows = [v for v in val if v["ensemble"] in (ens, "any")]
    steps = sorted({int(v["step"]) for v in rows})
    if not steps:
        return []
    out = [f"Validation MAE (mm, mean over the seeds run) by step, {ens} ensemble:", "",
           "| row | " + " | ".join(str(s) for s in steps) + " |", "|---|" + "---:|" * len(steps)]
    for name in ROW_ORDER:
        cells = []
        for s in steps:
            v = [float(r["mae"]) for r in rows if r["row"] == name and int(r["step"]) == s]
            cells.append(f"{sum(v) / len(v):.0f}" if v else "")
        if any(cells):
            out.append(f"| {ROW_NAMES[name]} | " + " | ".join(cells) + " |")
    return out + [""]


def render_config(config, runs, cong, val):
    """The markdown section of one configuration: a table per ensemble, then the validation curve."""
    runs = [r for r in runs if r["config"] == config]
    cong = [r for r in cong if r["config"] == config]
    val = [r for r in val if r["config"] == config]
    teachers = {r["row"]: r for r in runs if r["ensemble"] == "teacher"}
    out = [f"## Configuration `{config}`", ""]
    seen = [r["ensemble"] for r in runs if r["ensemble"] not in ("any", "teacher")]
    for ens in [e for e in ENSEMBLES if e in seen] + sorted(set(seen) - set(ENSEMBLES)):
        rows = [r for r in runs if r["ensemble"] in (ens, "any")]
        ens_runs = [r for r in runs if r["ensemble"] == ens]
        if not ens_runs:
            continue
        members = ens_runs[0]["teachers"].split()
        best = min((t for t in members if t in teachers), key=lambda t: float(teachers[t]["mae"]), default=None)
        out += [f"### {ens} ensemble: {', '.join(members)}", ""]
        out += ["| row | seeds | MAE | RMSE | iMAE | iRMSE | beats all % | neg. flips vs best % | val MAE mid → last |",
                "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for name in ROW_ORDER:
            sel = sorted((r for r in rows if r["row"] == name), key=lambda r: int(r["seed"]))
            if not sel:
                continue
            vals = {k: [float(r[k]) for r in sel] for k in ("mae", "rmse", "imae", "irmse")}
            beats = [float(r["beats_all"]) for r in sel if r["beats_all"] and r["ensemble"] == ens]
            flips = [float(c["negative_flip"]) for c in cong if c["ensemble"] == ens and c["row"] == name
                     and c["teacher"] == best]
            curve = " / ".join(f"{r['val_mae_mid']}→{r['val_mae_last']}" for r in sel if r["val_mae_last"])
            out.append(f"| {ROW_NAMES[name]} | {', '.join(r['seed'] for r in sel)} | {fmt(vals['mae'])} | "
                       f"{fmt(vals['rmse'])} | {fmt(vals['imae'], 2)} | {fmt(vals['irmse'], 2)} | {fmt(beats)} | "
                       f"{fmt(flips)} | {curve} |")
        for t in members:
            if t in teachers:
                r = teachers[t]
                out.append(f"| teacher: {t}{' (best)' if t == best else ''} | – | {float(r['mae']):.1f} | "
                           f"{float(r['rmse']):.1f} | {float(r['imae']):.2f} | {float(r['irmse']):.2f} | | | |")
        out.append("")
        curve = validation_curve(val, ens)
        if curve:
            out += curve
    commits = sorted({r["commit"] for r in runs})
    out += [f"Commits of these runs: {', '.join(commits) if commits else '–'}.", ""]
    return out


def cmd_render(a):
    runs = read_rows(os.path.join(a.results, "runs.csv"))
    cong = read_rows(os.path.join(a.results, "congruence.csv"))
    val = read_rows(os.path.join(a.results, "validation.csv"))
    configs = []
    for r in runs:
        if r["config"] not in configs:
            configs.append(r["config"])
    if a.config:
        if a.config not in configs:
            fail(f"no run of configuration {a.config} in {a.results}/runs.csv")
        configs = [a.config]
    out = [f"# {a.title}", "",
           "Written by `tools/native_table.py render` from `runs.csv` (one line per run, per-seed values kept),",
           "one section per configuration, in the order of their first run.",
           f"Mean ± sample std over seeds; MAE, RMSE in mm, iMAE, iRMSE in 1/km, on {a.test_set}.",
           "Congruence (tolerance as `mondi eval`): *beats all* = share of pixels where the student is right and",
           "every teacher wrong; *neg. flips vs best* = share of pixels the best teacher (lowest MAE) gets right",
           "and the student wrong.", ""]
    for c in configs:
        out += render_config(c, runs, cong, val)
    with open(os.path.join(a.results, "table.md"), "w") as f:
        f.write("\n".join(out))
    return 0


def cmd_selftest(a):
    """Teachers of a tiny synthetic test set as predictions: the parsed means must be eval's own."""
    if os.path.exists(a.work):
        shutil.rmtree(a.work)
    data, res = os.path.join(a.work, "data"), os.path.join(a.work, "results")

    def run(*args, stdout=None):
        r = subprocess.run([a.mondi_bin, *args], stdout=stdout, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            fail(f"selftest: mondi {args[0]} failed: {r.stderr.strip()}")

    run("synth", "--output_path", data, "--seed", "3", "--n_train", "0", "--n_val", "0", "--n_test", "3",
        "--height", "32", "--width", "48", "--n_points", "40", "--quiet")
    te = os.path.join(data, "testing", "void", "void_test")
    run("teachers", "--method", "nearest", "harmonic", "--image_path", f"{te}_image_40.txt", "--sparse_depth_path",
        f"{te}_sparse_depth_40.txt", "--output_path", os.path.join(data, "t"), "--output_list_prefix", f"{te}_t",
        stdout=subprocess.DEVNULL)
    teachers = [f"{te}_t-nearest.txt", f"{te}_t-harmonic.txt"]
    checks = 0
    for seed, pred in ((1, teachers[0]), (2, teachers[1])):
        rd = os.path.join(a.work, f"run{seed}")
        os.makedirs(rd)
        with open(os.path.join(rd, "test_eval.txt"), "w") as out:
            # Seed 1 also writes error maps, whose note `mondi eval` prints after the table.
            extra = ["--error_map_path", os.path.join(rd, "errors")] if seed == 1 else []
            run("eval", "--prediction_path", pred, "--ground_truth_path", f"{te}_ground_truth_40.txt", "--range",
                "void", "--teacher_paths", *teachers, "--output_csv", os.path.join(rd, "m.csv"), *extra, stdout=out)
        ns = argparse.Namespace(results=res, config="selftest", ensemble="e", row="mean", seed=seed, commit="x",
                                teacher_hash="h", teachers=["nearest", "harmonic"], run=rd)
        if cmd_has(ns) != 1:
            fail("selftest: an unrecorded run was reported as recorded")
        cmd_record(ns)
        if cmd_has(ns) != 0:
            fail("selftest: a recorded run was not found")
        got = read_rows(os.path.join(res, "runs.csv"))[-1]
        per_image = [r for r in read_rows(os.path.join(rd, "m.csv")) if int(r["n_pixels"]) > 0]
        for k, col in (("mae", "mae_mm"), ("rmse", "rmse_mm"), ("imae", "imae_per_km"), ("irmse", "irmse_per_km")):
            want = sum(float(r[col]) for r in per_image) / len(per_image)
            if abs(float(got[k]) - want) > 1e-3 * max(1.0, abs(want)):
                fail(f"selftest: {k} read as {got[k]}, the per-image mean is {want}")
            checks += 1
        flips = [r for r in read_rows(os.path.join(res, "congruence.csv")) if r["seed"] == str(seed)]
        if [c["teacher"] for c in flips] != ["nearest", "harmonic"]:
            fail("selftest: congruence rows do not name the two teachers in order")
        # A teacher predicting itself is never flipped against.
        if float(flips[seed - 1]["negative_flip"]) != 0.0:
            fail("selftest: the prediction's own teacher shows negative flips")
        checks += 2
    ns.teacher_hash = "other"
    ns.seed = 3
    if subprocess.run([sys.executable, __file__, "record", "--results", res, "--config", "selftest", "--ensemble", "e",
                       "--row", "mean", "--seed", "3", "--commit", "x", "--teacher_hash", "other", "--teachers",
                       "nearest", "harmonic", "--run", rd], capture_output=True).returncode == 0:
        fail("selftest: a run on other teacher maps was recorded into the same table")
    cmd_render(argparse.Namespace(results=res, config="selftest", title=TITLE, test_set=TEST_SET))
    table = open(os.path.join(res, "table.md")).read()
    if "| mean | 1, 2 |" not in table:
        fail("selftest: the rendered table has no two-seed 'mean' row")
    print(f"native_table.py selftest: {checks + 2} checks passed")
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    st = sub.add_parser("selftest")
    st.add_argument("--mondi_bin", required=True)
    st.add_argument("--work", required=True)
    for name in ("has", "record", "render"):
        s = sub.add_parser(name)
        s.add_argument("--results", required=True)
        s.add_argument("--config", required=name != "render")
        if name != "render":
            s.add_argument("--ensemble", required=True)
            s.add_argument("--row", required=True)
            s.add_argument("--seed", type=int, required=True)
        if name == "render":
            s.add_argument("--title", default=TITLE, help="heading of table.md")
            s.add_argument("--test_set", default=TEST_SET, help="what the metrics are measured on")
        if name == "record":
            s.add_argument("--commit", required=True)
            s.add_argument("--teacher_hash", required=True)
            s.add_argument("--teachers", nargs="+", required=True)
            s.add_argument("--run", required=True)
    a = p.parse_args()
    try:
        return {"has": cmd_has, "record": cmd_record, "render": cmd_render, "selftest": cmd_selftest}[a.cmd](a)
    except (KeyError, ValueError) as e:
        fail(f"a results or run file is not in the expected format ({type(e).__name__}: {e})")


if __name__ == "__main__":
    sys.exit(main())
