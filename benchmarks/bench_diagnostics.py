"""Accuracy, speed and memory of every diagnostic method on the default dataset.

Generates the dataset of a sweep config if its folder does not hold a verified one
(``configs/default.toml`` into ``data/default``: 1980 runs, ~10 GB, minutes on 2
cores), then, for every registered method, runs ``diagnostics train`` on its
train/val splits and ``diagnostics evaluate`` on the test split, each in a process of
its own whose wall time and peak memory (with every worker process) are measured,
and prints:

- accuracy per method per SNR (windows) on five parts of the split: the test
  records at the speeds trained on; the same without the faults narrower than
  0.2 mm (a ball of the support bearings drops 68 nm into a 0.05 mm inner-race
  defect, 1.1 um into a 0.2 mm one: docs/model.md §4); the held-out speeds, with and
  without those; the whole split (also at record level, majority vote); and at
  SNR >= 0 dB by true class and fault width, on the trained and the held-out speeds;
- the healthy signal's RSS by speed and how much of the clean signal a fault makes
  (the ground truth behind the accuracy by width and by speed);
- per method: training and evaluation time, windows per second end to end
  (``diagnostics evaluate``: read the split from Parquet, cut, score, write) and
  compute only (windows already in memory), and peak memory of train and evaluate on
  the whole dataset and on a view of every ``--memory-view``-th shard: flat in the
  dataset's size where the two agree;
- where a method reports BPFI findings (metrics.json ``bpfi``): the share of
  inner-race records of width >= 0.2 mm at SNR >= 0 dB in which BPFI is found on the
  faulted bearing, and within one bin;
- PASS/FAIL against the targets: the ``--target-method`` (default cnn) >= 99 % at
  SNR >= 0 dB and >= 90 % at -6 dB on the trained speeds, with and without the
  narrow faults, and ahead of every other method below 0 dB; BPFI within one bin in
  >= 95 % of those inner-race records; every method >= 95 % on the held-out speeds;
  the whole bench within 60 minutes.

Every method runs with the CLI's defaults unless ``--options METHOD=FLAGS`` adds
``diagnostics train`` flags for it, e.g. the CNN of the report's table:

    .venv/bin/python benchmarks/bench_diagnostics.py --options "cnn=--channels \
        acc_bR1_x,acc_bR1_y,acc_bL1_x,acc_bL1_y,acc_c_x,acc_c_y --config configs/bench/cnn.toml"
    .venv/bin/python benchmarks/bench_diagnostics.py --config configs/quick.toml \
        --dataset data/quick --out data/bench-quick --options "cnn=--epochs 2"   # small

Runs go to ``OUT/runs/<method>``, the printed summary also to
``OUT/summary-<split>.json``; ``--figures DIR`` also draws accuracy against SNR and
against fault width, and the detection limits, into ``DIR/<sweep name>-*.png``
(benchmarks/figures.py), each with this command along its foot. ``--eval-split val``
evaluates on the validation split instead (for choosing options without looking at
the test split); ``--reuse`` keeps trained run folders and finished evaluations. The speed of each method against the
code it replaced is measured by benchmarks/bench_diagnostics_speed.py.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
import time

import numpy as np
import pandas as pd

from datagen.dataset import (CLASSES, JOURNAL, MANIFEST, DatasetError, open_dataset,
                             read_records, verify)
from datagen import simulate
from datagen.generation.generator import generate
from diagnostics.methods import METHOD_FILE, METHODS, load_method
from diagnostics.evaluation.findings import bpfi_found
from diagnostics.evaluation.limits import limits_table
from diagnostics.evaluation.metrics import aggregate_records
from diagnostics.representations.windows import load_windows
from figures import (accuracy_by_snr, accuracy_by_width, command_line, detection_limits,
                     figures_folder)
from method_options import add_options_argument, method_flags
from peak_memory import run_measured

HELD_OUT_SPEED_HZ = 55.0          # default.toml: operating.hp_speed_hz above 55 -> test
BPFI_MIN_WIDTH_MM = 0.2
TARGETS = {"high_snr": 0.99, "minus6": 0.90, "bpfi": 0.95, "held_out": 0.95,
           "bench_minutes": 60.0}
COMPUTE_SAMPLE = 2048             # windows timed in memory, for compute-only speed


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default="configs/default.toml", help="sweep TOML to generate")
    p.add_argument("--dataset", default="data/default", help="dataset folder")
    p.add_argument("--out", default="data/bench", help="folder of the runs and the summary")
    p.add_argument("--methods", default=",".join(METHODS), help="comma-separated methods")
    add_options_argument(p, "diagnostics train flags for one method")
    p.add_argument("--eval-split", default="test", choices=("val", "test"))
    p.add_argument("--target-method", default="cnn",
                   help="the method the accuracy targets are about")
    p.add_argument("--memory-view", type=int, default=4, metavar="K",
                   help="also train and evaluate on every K-th shard, for peak memory at a "
                        "second size (0: skip)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--reuse", action="store_true", help="keep trained runs and evaluations")
    p.add_argument("--regenerate", action="store_true", help="regenerate the dataset")
    p.add_argument("--figures", metavar="DIR", help="also write the figures (PNG) here, e.g. "
                                                    "docs/figures")
    args = p.parse_args(argv)
    args.methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in args.methods if m not in METHODS]
    if unknown:
        p.error(f"--methods: unknown {unknown[0]!r}; expected some of " + ", ".join(METHODS))
    args.flags = method_flags(p, args.options, METHODS)
    args.figures = figures_folder(p, args.figures)
    return args


# --------------------------------------------------------------------------- dataset


def ensure_dataset(config: str, root: Path, regenerate: bool) -> float:
    """A verified dataset in root: kept when it verifies, resumed when a generation
    was interrupted, generated when absent (or with regenerate). Returns the seconds
    it took to generate (0 when kept)."""
    if (root / MANIFEST).is_file() and not regenerate:
        start = time.perf_counter()
        try:
            problems = verify(root)
        except DatasetError as err:       # e.g. an older schema
            problems = [str(err)]
        if problems:
            sys.exit(f"bench: {root} does not verify ({problems[0]}); pass --regenerate")
        print(f"dataset {root}: verified in {time.perf_counter() - start:.0f} s")
        return 0.0
    resume = (root / JOURNAL).is_file() and not regenerate
    start = time.perf_counter()
    generate(config, root, resume=resume, overwrite=not resume, progress=False)
    seconds = time.perf_counter() - start
    print(f"dataset {root}: {'resumed' if resume else 'generated'} from {config} in "
          f"{seconds:.0f} s")
    return seconds


def shard_view(root: Path, every: int, out: Path) -> Path:
    """A dataset folder in out that holds every ``every``-th record shard of root
    (links) and root's manifest restricted to them, its counts those of the shards.
    Shards hold whole runs, in run order, so the view keeps every group and split in
    about the same shares."""
    view = out / f"view-every{every}"
    manifest = json.loads((root / MANIFEST).read_text())
    manifest["shards"] = manifest["shards"][::every]
    (view / "records").mkdir(parents=True, exist_ok=True)
    for name in [manifest["runs"]["path"]] + [s["path"] for s in manifest["shards"]]:
        link = view / name
        if not link.is_symlink():
            link.symlink_to((root / name).resolve())
    (view / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    records = open_dataset(view).read(columns=["split", "fault_type"])
    manifest["counts"] = {**manifest["counts"], "shards": len(manifest["shards"]),
                          "records": len(records),
                          **{c: records[c].value_counts().sort_index().to_dict()
                             for c in ("split", "fault_type")}}
    (view / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    return view


# --------------------------------------------------------------------------- runs


def diagnostics(argv: list[str]):
    """``diagnostics ARGV`` in a process of its own, timed and its memory measured."""
    print("$ diagnostics " + " ".join(argv), flush=True)
    run = run_measured([sys.executable, "-m", "diagnostics.cli", *argv])
    if run.returncode:
        sys.exit(f"bench: diagnostics {argv[0]} failed (exit {run.returncode})")
    return run


def train_and_evaluate(method: str, dataset: Path, rundir: Path, split: str,
                       args: argparse.Namespace) -> dict:
    """Train (or reuse) a method's run folder and evaluate it on ``split``; its
    trained_on, metrics.json (with the evaluation's seconds and peak memory) and
    per-window predictions."""
    measured = rundir / "bench_measured.json"
    evaluation = rundir / f"eval-{split}"
    if not (args.reuse and measured.is_file()):
        fit = diagnostics(["train", str(dataset), "--method", method, "--out", str(rundir),
                           "--overwrite", "--seed", str(args.seed), *args.flags.get(method, [])])
        run = diagnostics(["evaluate", str(rundir), str(dataset), "--split", split,
                           "--out", str(evaluation)])
        measured.write_text(json.dumps({
            "train_seconds": fit.seconds, "train_peak_mb": fit.total_mb,
            "eval_seconds": run.seconds, "eval_peak_mb": run.total_mb}) + "\n")
    report = json.loads((evaluation / "metrics.json").read_text())
    report.update(json.loads(measured.read_text()))
    report["predictions"] = pd.read_csv(evaluation / "predictions.csv")
    report["trained_on"] = json.loads((rundir / METHOD_FILE).read_text())["trained_on"]
    return report


def limits_tables(reports: dict, methods: list[str], split: str, summary: dict) -> None:
    """Each method's detection limit per SNR (metrics.json ``detection_limits``): the
    smallest fault width from which every wider one is recalled at >= 90 % with <= 5 %
    false alarms."""
    print(f"\ndetection limit (mm) by SNR, windows, {split} split (>= 90 % recall of every "
          "wider fault, <= 5 % false alarms; '-': not reached)")
    tables = {m: limits_table(reports[m]["detection_limits"]) for m in methods
              if "detection_limits" in reports[m]}
    levels = sorted({level for t in tables.values() for level in t["snr_db"]},
                    key=lambda v: math.inf if v == "inf" else float(v))
    print(f"{'SNR':>8} " + " ".join(f"{m:>16}" for m in tables))
    for level in levels:
        cells = []
        for m, table in tables.items():
            row = table[table["snr_db"] == level]
            value = None if row.empty else row["limit_width_mm"].iloc[0]
            value = None if value is None or pd.isna(value) else float(value)
            summary["methods"][m].setdefault("limit_width_mm", {})[str(level)] = value
            cells.append("-" if value is None else f"{value:g}")
        print(f"{str(level):>8} " + " ".join(f"{c:>16}" for c in cells))


def compute_speed(rundir: Path, dataset: Path, split: str) -> float:
    """Windows per second of the method's scoring alone, over an evenly spaced sample
    of up to COMPUTE_SAMPLE windows of the split held in memory."""
    model = load_method(rundir)
    X, _, meta = load_windows(dataset, split, model.window_for(open_dataset(dataset)))
    pick = np.linspace(0, len(X) - 1, min(COMPUTE_SAMPLE, len(X))).astype(int)
    X, meta = np.asarray(X)[pick], meta.iloc[pick].reset_index(drop=True)
    start = time.perf_counter()
    model.decision_function(X, meta)
    return len(X) / (time.perf_counter() - start)


def _labels(frame: pd.DataFrame, column: str) -> np.ndarray:
    return frame[column].map({name: i for i, name in enumerate(CLASSES)}).to_numpy()


def record_level(pred: pd.DataFrame) -> pd.DataFrame:
    """One row per record of a predictions.csv frame: the CLI's majority vote (ties to
    the highest mean class score) with the record's first window's metadata."""
    scores = pred[[f"score_{name}" for name in CLASSES]].to_numpy(dtype=float)
    y_true, y_pred, _, meta = aggregate_records(_labels(pred, "true"), _labels(pred, "predicted"),
                                                np.nan_to_num(scores, neginf=-1e3), pred)
    meta = meta.copy()
    meta["correct"] = y_true == y_pred
    return meta


def accuracy(frame: pd.DataFrame) -> tuple[float, int]:
    if "correct" not in frame:
        frame = frame.assign(correct=frame["true"] == frame["predicted"])
    return (float(frame["correct"].mean()) if len(frame) else math.nan), len(frame)


def snr_levels(snr: pd.Series) -> list[tuple[str, object]]:
    """(label, selector) per SNR level in snr, clean first, then pooled SNR >= 0 dB;
    a selector maps an snr_db Series to a boolean mask."""
    values = sorted(snr.unique(), key=lambda v: -v)
    levels = [("clean" if v == math.inf else f"{v:g} dB", lambda s, v=v: (s == v).to_numpy())
              for v in values]
    return levels + [(">=0 dB", lambda s: (s >= 0).to_numpy())]


def bpfi_figures(pred: pd.DataFrame, threshold_db: float) -> dict:
    """Envelope: over inner-race records of width >= 0.2 mm at SNR >= 0 dB, the share
    with BPFI found (in the majority of the record's windows: evaluation.bpfi_found)
    and, of those, the share within one bin (|error| <= bin in those windows)."""
    inner = pred[(pred["true"] == "inner") & (pred["fault_width_mm"] >= BPFI_MIN_WIDTH_MM)
                 & (pred["snr_db"] >= 0)].copy()
    missing = [c for c in ("line_db_bpfi", "located_at", "fault_location") if c not in inner]
    if missing:
        sys.exit(f"envelope predictions.csv without {missing[0]} (an older evaluation): "
                 "run the bench again without --reuse")
    inner["found"] = bpfi_found(inner, threshold_db, inner["fault_location"])
    error_hz = (inner["estimated_fault_hz"] - inner["bpfi_hz"]).abs()
    inner["in_bin"] = inner["found"] & (error_hz <= inner["bin_hz"])
    per_record = inner.groupby("record_id")[["found", "in_bin"]].mean()
    found = per_record["found"] > 0.5
    in_bin = per_record["in_bin"] > 0.5
    n = len(per_record)
    return {"n_records": n, "found_rate": float(found.mean()) if n else math.nan,
            "in_bin_of_found": float(in_bin[found].mean()) if found.any() else math.nan,
            "found_in_bin_rate": float(in_bin.mean()) if n else math.nan,
            "by_width": {f"{w:g}": float(g) for w, g in inner.groupby("fault_width_mm")["found"]
                         .mean().items()}}


# --------------------------------------------------------------------------- report


VISIBILITY_FAULTS = (("inner", 0.05), ("inner", 0.1), ("inner", 0.2), ("inner", 0.4),
                     ("outer", 0.2), ("ball", 0.2))


def fault_visibility(speeds_hz=(20.0, 30.0, 40.0, 50.0, 60.0),
                     faults=VISIBILITY_FAULTS) -> dict:
    """The healthy signal's RMS (m/s^2) and the part of the clean signal a fault
    (type, width_mm) adds, in dB against it: RMS of (faulty - healthy) over the healthy
    RMS, acc_bR1_y, the same scenario (support_right, ratio 1.5, 0.5 s, default phases;
    the outer-race defect in the load zone) with and without the fault. Prints and
    returns {speed: {"healthy_rms": ..., "<type> <width>": dB}}."""
    base = {"simulation.duration_s": 0.5, "fault.location": "support_right",
            "fault.depth_mm": 1.0, "operating.speed_ratio": 1.5}
    names = [f"{kind} {width:g}" for kind, width in faults]
    print("\nthe clean signal, acc_bR1_y: healthy RMS, and the part a fault at support_right "
          "adds (dB re the healthy signal; widths in mm)")
    print(f"{'HP speed':>9} {'RMS m/s^2':>10} " + " ".join(f"{n:>10}" for n in names))
    table = {}
    for speed in speeds_hz:
        scenario = {**base, "operating.hp_speed_hz": speed}
        healthy = simulate(overrides={**scenario, "fault.type": "normal"}).channels["acc_bR1_y"]
        healthy = np.asarray(healthy, dtype=float)
        row = {"healthy_rms": float(healthy.std())}
        for name, (kind, width) in zip(names, faults):
            fault = {"fault.type": kind, "fault.width_mm": width}
            if kind == "outer":
                fault["fault.phase_deg"] = -90.0
            faulty = simulate(overrides={**scenario, **fault}).channels["acc_bR1_y"]
            added = np.asarray(faulty, dtype=float) - healthy
            row[name] = float(20 * np.log10(added.std() / healthy.std()))
        table[f"{speed:g}"] = row
        print(f"{speed:7g} Hz {row['healthy_rms']:10.3f} "
              + " ".join(f"{row[n]:10.1f}" for n in names))
    return table


def holds_out_speeds(dataset: Path) -> bool:
    """Whether every record above HELD_OUT_SPEED_HZ is in the dataset's test split."""
    records = read_records(dataset, columns=["split", "hp_speed_hz"])
    fast = records[records["hp_speed_hz"] > HELD_OUT_SPEED_HZ]
    return len(fast) > 0 and bool((fast["split"] == "test").all())


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def pct(x: float) -> str:
    return "   n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:6.2f}"


# Parts of the split the figures are broken into: (name, rows kept). The accuracy
# targets read "trained speeds" (the held-out speeds have their own target); the
# ">= 0.2 mm" part drops the faults narrower than the envelope target's width.
def _wide(f: pd.DataFrame) -> pd.Series:
    return (f["true"] == "normal") | (f["fault_width_mm"] >= BPFI_MIN_WIDTH_MM)


SCOPES = (
    ("trained speeds", lambda f: f["hp_speed_hz"] <= HELD_OUT_SPEED_HZ),
    (f"trained speeds, faults >= {BPFI_MIN_WIDTH_MM:g} mm",
     lambda f: (f["hp_speed_hz"] <= HELD_OUT_SPEED_HZ) & _wide(f)),
    ("held-out speeds", lambda f: f["hp_speed_hz"] > HELD_OUT_SPEED_HZ),
    (f"held-out speeds, faults >= {BPFI_MIN_WIDTH_MM:g} mm",
     lambda f: (f["hp_speed_hz"] > HELD_OUT_SPEED_HZ) & _wide(f)),
    ("whole split", lambda f: np.ones(len(f), dtype=bool)),
)


def _kept(levels: dict, methods: list[str], level: str, keep) -> dict[str, pd.DataFrame]:
    """Each method's rows of ``level`` (windows or records) that ``keep`` selects."""
    return {m: levels[m][level][np.asarray(keep(levels[m][level]))] for m in methods}


def accuracy_table(levels: dict, methods: list[str], level: str, scope: str, keep,
                   split: str, summary: dict) -> None:
    """Print accuracy (%) by SNR of every method on the rows ``keep`` selects; store
    it in summary["methods"][m][level][scope]."""
    frames = _kept(levels, methods, level, keep)
    print(f"\naccuracy (%) by SNR, {level}, {split} split, {scope}")
    print(f"{'SNR':>8} " + " ".join(f"{m:>16}" for m in methods))
    for label, select in snr_levels(levels[methods[0]][level]["snr_db"]):
        cells = []
        for m in methods:
            frame = frames[m]
            acc = accuracy(frame[select(frame["snr_db"])])[0]
            cells.append(acc)
            summary["methods"][m].setdefault(level, {}).setdefault(scope, {})[label] = acc
        print(f"{label:>8} " + " ".join(f"{pct(a):>16}" for a in cells))
    for m in methods:
        summary["methods"][m][level][scope]["all"] = accuracy(frames[m])[0]
    print(f"{'all':>8} " + " ".join(f"{pct(summary['methods'][m][level][scope]['all']):>16}"
                                     for m in methods))
    print(f"{'n':>8} " + " ".join(f"{len(frames[m]):>16}" for m in methods))


def class_width_table(levels: dict, methods: list[str], scope: str, keep, split: str,
                      summary: dict) -> None:
    """Print window accuracy (%) at SNR >= 0 dB by true class and fault width on the
    rows ``keep`` selects (where the errors of a scope lie); store it in
    summary["methods"][m]["by_class_width"][scope]."""
    frames = {m: f[f["snr_db"] >= 0] for m, f in _kept(levels, methods, "windows", keep).items()}
    print(f"\naccuracy (%) at SNR >= 0 dB by class and fault width, windows, {split} split, "
          f"{scope}")
    print(f"{'class':>16} {'width':>8} " + " ".join(f"{m:>16}" for m in methods)
          + "  n (windows, per method)")
    groups = frames[methods[0]].groupby(["true", "fault_width_mm"]).size().index
    for true, width in groups:
        cells, counts = [], []
        for m in methods:
            f = frames[m]
            acc, n = accuracy(f[(f["true"] == true) & (f["fault_width_mm"] == width)])
            cells.append(acc)
            counts.append(str(n))
            summary["methods"][m].setdefault("by_class_width", {}).setdefault(scope, {})[
                f"{true} {width:g} mm"] = acc
        print(f"{true:>16} {width:8g} " + " ".join(f"{pct(a):>16}" for a in cells)
              + "  " + "/".join(counts))


def summarize(methods: list[str], reports: dict, speeds: dict, memory: dict, split: str,
              target: str) -> dict:
    """Print the tables and the targets; returns the figures as a dict."""
    summary: dict = {"split": split, "methods": {m: {} for m in methods}}
    levels = {m: {"windows": reports[m]["predictions"],
                  "records": record_level(reports[m]["predictions"])} for m in methods}
    for scope, keep in SCOPES:
        accuracy_table(levels, methods, "windows", scope, keep, split, summary)
    accuracy_table(levels, methods, "records", "whole split", SCOPES[-1][1], split, summary)
    for scope, keep in (SCOPES[0], SCOPES[2]):
        class_width_table(levels, methods, scope, keep, split, summary)

    limits_tables(reports, methods, split, summary)

    print("\ntiming and memory (this machine's cores; peak RSS of the process and its "
          "workers)")
    print(f"{'method':>16} {'train s':>9} {'eval s':>8} {'win/s e2e':>10} {'win/s compute':>14}"
          f" {'e2e/compute':>12} {'train MB':>9} {'eval MB':>8}" + (
              f" {'train MB view':>14} {'eval MB view':>13}" if memory else ""))
    for m in methods:
        r = reports[m]
        n = len(levels[m]["windows"])
        e2e = n / r["eval_seconds"]
        timing = {"train_seconds": r["train_seconds"], "eval_seconds": r["eval_seconds"],
                  "windows_per_s_end_to_end": e2e, "windows_per_s_compute": speeds[m],
                  "train_peak_mb": r["train_peak_mb"], "eval_peak_mb": r["eval_peak_mb"],
                  **({f"view_{k}": v for k, v in memory[m].items()} if memory else {})}
        summary["methods"][m]["timing"] = timing
        line = (f"{m:>16} {r['train_seconds']:9.1f} {r['eval_seconds']:8.1f} {e2e:10.1f} "
                f"{speeds[m]:14.1f} {e2e / speeds[m]:12.2f} {r['train_peak_mb']:9.0f} "
                f"{r['eval_peak_mb']:8.0f}")
        if memory:
            line += f" {memory[m]['train_peak_mb']:14.0f} {memory[m]['eval_peak_mb']:13.0f}"
        print(line)
        print(f"{'':>16} window " + json.dumps(r["window"]) + "; "
              + json.dumps({k: v for k, v in r["trained_on"].items()
                            if k not in ("dataset", "dataset_name")}))

    print("\ntargets")
    checks = []
    if target in methods:
        checks += accuracy_checks(summary, methods, SCOPES[0][0], target)
        checks += accuracy_checks(summary, methods, SCOPES[1][0], target)
    for m in methods:
        findings = reports[m].get("bpfi")
        if not findings or not findings.get("n_inner_windows"):
            continue
        bpfi = bpfi_figures(reports[m]["predictions"], findings["threshold_db"])
        summary["methods"][m]["bpfi"] = bpfi
        print(f"{m}: inner threshold {findings['threshold_db']:g} dB; inner-race records, width "
              f">= {BPFI_MIN_WIDTH_MM:g} mm, SNR >= 0 dB: {bpfi['n_records']}; BPFI found in "
              f"{pct(bpfi['found_rate'])} %, of those within one bin {pct(bpfi['in_bin_of_found'])}"
              f" %; found by width (windows): {bpfi['by_width']}")
        if bpfi["n_records"]:
            checks.append((f"{m} finds BPFI within one bin in >= 95 % of inner records "
                           f"(width >= 0.2 mm, SNR >= 0 dB): {pct(bpfi['found_in_bin_rate'])} %",
                           bpfi["found_in_bin_rate"] >= TARGETS["bpfi"]))
    for m in methods:
        for scope in (SCOPES[2][0], SCOPES[3][0]):
            held = summary["methods"][m]["windows"][scope]
            if math.isnan(held["all"]):
                checks.append((f"{m}: no {split} records in {scope}", None))
                continue
            for label in ("all", ">=0 dB"):
                snr = "every SNR" if label == "all" else "SNR >= 0 dB"
                checks.append((f"{m} >= 95 % on the {scope} ({snr}): {pct(held[label])} %",
                               held[label] >= TARGETS["held_out"]))
    summary["checks"] = checks
    return summary


def accuracy_checks(summary: dict, methods: list[str], scope: str, target: str) -> list:
    """(text, pass) of the target method's accuracy targets on one scope (windows)."""
    got = summary["methods"][target]["windows"][scope]
    checks = [(f"{target} >= 99 % at SNR >= 0 dB ({scope}): {pct(got['>=0 dB'])} %",
               got[">=0 dB"] >= TARGETS["high_snr"])]
    if "-6 dB" in got:
        checks.append((f"{target} >= 90 % at -6 dB ({scope}): {pct(got['-6 dB'])} %",
                       got["-6 dB"] >= TARGETS["minus6"]))
    others = [m for m in methods if m != target]
    for label in (g for g in got if g.endswith(" dB") and not g.startswith(">=")
                  and float(g.split()[0]) < 0):
        if not others:
            checks.append((f"{target} ahead of every other method at {label}: none run", None))
            continue
        best = max((summary["methods"][m]["windows"][scope][label], m) for m in others)
        checks.append((f"{target} ahead of every other method at {label} ({scope}): "
                       f"{pct(got[label])} % vs {best[1]} {pct(best[0])} %", got[label] > best[0]))
    return checks


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    start = time.perf_counter()
    dataset, out = Path(args.dataset), Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    generation_seconds = ensure_dataset(args.config, dataset, args.regenerate)
    reports, speeds, memory = {}, {}, {}
    for method in args.methods:
        reports[method] = train_and_evaluate(method, dataset, out / "runs" / method,
                                             args.eval_split, args)
        speeds[method] = compute_speed(out / "runs" / method, dataset, args.eval_split)
    if args.memory_view:
        view = shard_view(dataset, args.memory_view, out)
        for method in args.methods:
            small = train_and_evaluate(method, view, out / f"runs-every{args.memory_view}"
                                       / method, args.eval_split, args)
            memory[method] = {k: small[k] for k in ("train_peak_mb", "eval_peak_mb")}
    print(f"\nevaluated on {dataset} ({args.eval_split} split)"
          + (f"; memory also on {args.memory_view and view} (every {args.memory_view}-th "
             "shard)" if memory else ""))
    if args.eval_split == "val":
        print("note: the val split chose the thresholds and the best epochs; its figures "
              "compare options of one method, not methods")
    if not holds_out_speeds(dataset):
        print(f"note: {dataset} holds no speed out of training; its 'held-out speeds' are the "
              f"speeds above {HELD_OUT_SPEED_HZ:g} Hz, trained on like the others")
    summary = summarize(args.methods, reports, speeds, memory, args.eval_split,
                        args.target_method)
    minutes = (time.perf_counter() - start) / 60
    summary["checks"].append((f"the whole bench within {TARGETS['bench_minutes']:g} minutes: "
                              f"{minutes:.1f} (generation {generation_seconds / 60:.1f} of them)",
                              minutes <= TARGETS["bench_minutes"]))
    summary["targets"] = []
    for text, ok in summary.pop("checks"):
        print(f"  {'n/a ' if ok is None else verdict(bool(ok))}  {text}")
        summary["targets"].append({"target": text, "pass": None if ok is None else bool(ok)})
    if args.figures:
        write_figures(summary, reports, dataset, args.figures, args.seed)
    summary["clean_signal"] = fault_visibility()
    path = out / f"summary-{args.eval_split}.json"
    path.write_text(json.dumps(summary, indent=2, default=str) + "\n")
    print(f"\nsummary: {path}")
    return 0


def write_figures(summary: dict, reports: dict, dataset: Path, folder: Path, seed: int) -> None:
    """The bench's figures (benchmarks/figures.py) into folder, named by the sweep."""
    name = (open_dataset(dataset).manifest.get("config") or {}).get("name") or dataset.name
    footer = f"{command_line()}   ({summary['split']} split, seed {seed})"
    written = [
        accuracy_by_snr(summary, [SCOPES[0][0], SCOPES[2][0]],
                        folder / f"{name}-accuracy-snr.png", footer),
        accuracy_by_width(summary, SCOPES[0][0], folder / f"{name}-accuracy-width.png", footer),
        detection_limits({m: r.get("detection_limits") for m, r in reports.items()},
                         folder / f"{name}-detection-limits.png", footer)]
    for figure in written:
        if figure is not None:
            print(f"figure: {figure}")


if __name__ == "__main__":
    sys.exit(main())
