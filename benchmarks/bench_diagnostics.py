"""Accuracy and speed of the four diagnostic methods on the default dataset.

Generates the dataset of a sweep config if its folder does not hold a verified one
(``configs/default.toml`` into ``data/default``: ~1980 runs, ~10 GB, minutes on 2
cores), trains every method with ``diagnostics train`` on its train/val splits
(the envelope fits its thresholds and search window on val, the CNN early-stops
on val), evaluates each with ``diagnostics evaluate`` on the test split, and prints:

- accuracy per method per SNR (windows) on five parts of the split: the test
  records at the speeds trained on; the same without the faults narrower than
  0.2 mm (a ball of the support bearings drops 68 nm into a 0.05 mm inner-race
  defect, 1.1 um into a 0.2 mm one: MODEL.md 4); the held-out speeds, with and
  without those; the whole split (also at record level, majority vote); and at
  SNR >= 0 dB by true class and fault width, on the trained and the held-out speeds
  (where each method's errors lie);
- the healthy signal's RMS by speed and how much of the clean signal a fault makes
  (inner race by width, outer race and rolling element at 0.2 mm), by speed: the
  ground truth behind the accuracy by width, and behind the held-out speed (the
  healthy response grows 2.5x from 50 to 60 Hz, and keeps rising steeply above, so
  that the 0.2 mm faults sink 7.5-10 dB further under it);
- training time per method, and windows per second at inference on this machine's
  cores: end to end (``diagnostics evaluate``: read the split from Parquet, cut,
  score, write the outputs) and compute only (windows already in memory);
- for the envelope: the share of inner-race records of width >= 0.2 mm at SNR >= 0 dB
  (clean included) in which BPFI is found (evaluation.bpfi_found: the inner-race
  score and the line located near BPFI, searched within 2 % of it whatever the
  decision's window, both reach the fitted inner threshold, method.json
  params.thresholds_db.inner, and the fault is located on the faulted bearing), and
  the share of those whose estimated fault frequency is within one spectral bin of
  the record's BPFI;
- PASS/FAIL against the targets, on the trained speeds with and without the
  narrow faults: CNN >= 99 % at SNR >= 0 dB and >= 90 % at -6 dB (windows); the
  CNN ahead of every baseline at every SNR below 0 dB; then the envelope finding
  BPFI within one bin in >= 95 % of those inner-race records; every method >= 95 %
  on the held-out speeds (hp_speed_hz > 55, test only), with and without the
  narrow faults, at every SNR and at SNR >= 0 dB.

Runs go to ``OUT/runs/<method>`` (default ``data/bench``), the printed summary also
to ``OUT/summary-<split>.json``. Run it from the repository root:

    export NUMBA_CACHE_DIR=$PWD/.numba_cache
    nice -n 5 .venv/bin/python benchmarks/bench_diagnostics.py        # the full bench
    .venv/bin/python benchmarks/bench_diagnostics.py --config configs/quick.toml \\
        --dataset data/quick --out data/bench-quick --epochs 2        # a small one

``--methods envelope,cnn`` picks methods; ``--epochs`` and ``--max-minutes`` bound
the CNN's training (the cap in minutes turns into epochs from the seconds per epoch
of a previous CNN run in OUT, or of a one-epoch probe); ``--cnn-*`` options and
``--cnn-config`` (a TOML of method parameters: diagnostics.cnn.TrainConfig keys in a
[train] table, e.g. num_threads = 1, which on a shared machine trains ~20x faster
than two threads fighting for the cores) set the CNN's inputs and training;
``--features-config`` passes a TOML of parameters to both
feature methods (``time_features = [...]``: the statistics they use); ``--threads``
sets torch's threads at inference. ``--train-every K`` trains the
methods of ``--train-every-methods`` (default the two feature baselines, whose
kurtogram per 2048-sample window costs ~10-20 ms on one core, serially) on a view
of every K-th record shard (OUT/view-everyK: links and a restricted manifest;
shards hold whole runs in run order, so every group and split keeps about its
share); ``--test-every K`` evaluates every method on that view's test split, the
same records for all, into RUNDIR/eval-test-everyK. ``--eval-split val`` evaluates
on the validation split instead, for choosing options without looking at the test
split; ``--reuse`` keeps trained run folders and finished evaluations.

The bench as run for the report (2 shared cores, under an hour):

    B="nice -n 5 .venv/bin/python benchmarks/bench_diagnostics.py --threads 1"
    $B --methods envelope                                          # full train/val/test
    C="--methods cnn --epochs 8 --cnn-config configs/bench/cnn.toml \\
       --cnn-channels acc_bR1_x,acc_bR1_y,acc_bL1_x,acc_bL1_y,acc_c_x,acc_c_y"
    $B $C --cnn-length 8192                                        # seed 0
    $B $C --cnn-length 8192 --seed 1 --out data/bench-seed1        # the seeds' spread
    $B --methods features-rf --train-every 4 --test-every 4
    $B --methods features-linear --train-every 4 --test-every 4
    $B --train-every 4 --test-every 4 --reuse     # all four on the same test records
    $B --methods envelope,cnn --reuse             # the full test split
    $B --methods features-rf,features-linear --train-every 4 --test-every 4 \\
       --features-config configs/bench/ratios.toml --out data/bench_ratios

The CNN's window length was chosen on the validation split, trained on every fourth
shard (``L`` in 2048, 8192, 16384):

    $B $C --cnn-length L --train-every 4 --train-every-methods cnn --eval-split val \\
       --out data/bench-lenL

How much of the held-out gap is the extrapolation: the same sweep without its
holdout (the 60 Hz runs split 70/15/15 like the others, the same records), the CNN
and the envelope trained on it, and the runs above evaluated on its 60 Hz test runs:

    sed -e '/^.*split.holdout/,/^above/d' configs/default.toml > data/all_speeds.toml
    A="--config data/all_speeds.toml --dataset data/default_all_speeds"
    $B $A $C --cnn-length 8192 --out data/bench-all-speeds        # and --seed 1
    $B $A --methods envelope --out data/bench-all-speeds-env
    .venv/bin/diagnostics evaluate data/bench/runs/cnn data/default_all_speeds \\
       --out data/bench/runs/cnn/eval-all-speeds-test

Only the 60 Hz rows of that last evaluation compare: the other speeds' runs are split
anew in the sweep without its holdout, so some of its test runs were in the default
dataset's train and val splits.

configs/bench/cnn.toml trains on one thread without a progress bar;
configs/bench/ratios.toml keeps only the six ratio statistics (the baselines without
those that grow with the signal's level).
"""
from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import sys
import time

import numpy as np
import pandas as pd
import torch

from datagen.dataset import (CLASSES, JOURNAL, MANIFEST, RUNS, DatasetError, open_dataset,
                             read_records, verify)
from datagen.generation import generate
from datagen.simulation import simulate
from diagnostics import cli
from diagnostics.methods import METHOD_FILE, METHODS, load_method
from diagnostics.methods.envelope import bpfi_found
from diagnostics.metrics import aggregate_records
from diagnostics.windows import load_windows

HELD_OUT_SPEED_HZ = 55.0          # default.toml: operating.hp_speed_hz above 55 -> test
BPFI_MIN_WIDTH_MM = 0.2
TARGETS = {"cnn_high_snr": 0.99, "cnn_minus6": 0.90, "bpfi": 0.95, "held_out": 0.95}
COMPUTE_SAMPLE = 2048             # windows timed in memory, for compute-only speed


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default="configs/default.toml", help="sweep TOML to generate")
    p.add_argument("--dataset", default="data/default", help="dataset folder")
    p.add_argument("--out", default="data/bench", help="folder of the runs and the summary")
    p.add_argument("--methods", default=",".join(METHODS), help="comma-separated methods")
    p.add_argument("--eval-split", default="test", choices=("val", "test"))
    p.add_argument("--epochs", type=int, default=None, help="cnn: at most this many epochs")
    p.add_argument("--max-minutes", type=float, default=None,
                   help="cnn: cap the epochs so that training takes about this long")
    p.add_argument("--cnn-channels", help="comma-separated channel columns")
    p.add_argument("--cnn-length", type=int, help="window length in samples")
    p.add_argument("--cnn-overlap", type=int, help="window overlap in samples")
    p.add_argument("--cnn-normalization", help="none, window or record")
    p.add_argument("--cnn-target-fs", type=float, help="resample to this rate (Hz)")
    p.add_argument("--cnn-samples-per-rev", type=float,
                   help="order-track to this many samples per HP revolution")
    p.add_argument("--cnn-highpass-hz", type=float, help="high-pass records above this (Hz)")
    p.add_argument("--cnn-config", help="TOML of cnn method parameters ([train] table)")
    p.add_argument("--features-channels", help="comma-separated channels of the feature methods")
    p.add_argument("--features-config",
                   help="TOML of the feature methods' parameters (e.g. time_features = [...])")
    p.add_argument("--envelope-channels", help="channel of the envelope method")
    p.add_argument("--train-every", type=int, default=1, metavar="K",
                   help="the methods of --train-every-methods train on a view of every K-th "
                        "record shard (its train and val splits)")
    p.add_argument("--train-every-methods", default="features-rf,features-linear")
    p.add_argument("--test-every", type=int, default=1, metavar="K",
                   help="evaluate every method on the split of a view of every K-th shard")
    p.add_argument("--threads", type=int, default=None,
                   help="torch threads at inference (default: torch's own, every core); the "
                        "CNN's training threads are [train] num_threads of --cnn-config")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--reuse", action="store_true", help="keep trained runs and evaluations")
    p.add_argument("--regenerate", action="store_true", help="regenerate the dataset")
    args = p.parse_args(argv)
    args.methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    args.train_every_methods = [m.strip() for m in args.train_every_methods.split(",")]
    unknown = [m for m in args.methods + args.train_every_methods if m not in METHODS]
    if args.train_every < 1 or args.test_every < 1:
        p.error("--train-every and --test-every: expected integers >= 1")
    if unknown:
        p.error(f"--methods: unknown {unknown[0]!r}; expected some of " + ", ".join(METHODS))
    return args


# --------------------------------------------------------------------------- dataset


def ensure_dataset(config: str, root: Path, regenerate: bool) -> None:
    """A verified dataset in root: kept when it verifies, resumed when a generation
    was interrupted, generated when absent (or with regenerate)."""
    if (root / MANIFEST).is_file() and not regenerate:
        start = time.perf_counter()
        try:
            problems = verify(root)
        except DatasetError as err:       # e.g. an older schema
            problems = [str(err)]
        if problems:
            sys.exit(f"bench: {root} does not verify ({problems[0]}); pass --regenerate")
        print(f"dataset {root}: verified in {time.perf_counter() - start:.0f} s")
        return
    resume = (root / JOURNAL).is_file() and not regenerate
    start = time.perf_counter()
    generate(config, root, resume=resume, overwrite=not resume, progress=False)
    print(f"dataset {root}: {'resumed' if resume else 'generated'} from {config} in "
          f"{time.perf_counter() - start:.0f} s")


def shard_view(root: Path, every: int, out: Path) -> Path:
    """root itself (every 1) or a dataset folder in out that holds every ``every``-th
    record shard of root (links) and root's manifest restricted to them. Shards hold
    whole runs, in run order (group, grid point, realization), so the view keeps every
    group and split in about the same shares."""
    if every == 1:
        return root
    view = out / f"view-every{every}"
    manifest = json.loads((root / MANIFEST).read_text())
    manifest["shards"] = manifest["shards"][::every]
    manifest["counts"] = {**manifest["counts"], "shards": len(manifest["shards"]),
                          "records": sum(s["rows"] for s in manifest["shards"])}
    manifest["view_of"] = {"dataset": str(root.resolve()), "every_shard": every}
    (view / "records").mkdir(parents=True, exist_ok=True)
    for name in [RUNS] + [s["path"] for s in manifest["shards"]]:
        link = view / name
        if not link.is_symlink():
            try:
                link.symlink_to((root / name).resolve())
            except FileExistsError:     # another bench made it meanwhile
                pass
    text = json.dumps(manifest, indent=2) + "\n"
    path = view / MANIFEST
    if not path.is_file() or path.read_text() != text:
        tmp = view / f"{MANIFEST}.{os.getpid()}.tmp"
        tmp.write_text(text)
        tmp.replace(path)
    return view


# --------------------------------------------------------------------------- training


def _cli(argv: list[str]) -> None:
    print("$ diagnostics " + " ".join(argv), flush=True)
    code = cli.main(argv)
    if code:
        sys.exit(f"bench: diagnostics {argv[0]} failed (exit {code})")


def train_argv(method: str, dataset: Path, rundir: Path, args: argparse.Namespace,
               epochs: int | None) -> list[str]:
    argv = ["train", str(dataset), "--method", method, "--out", str(rundir), "--overwrite",
            "--seed", str(args.seed)]
    if method == "cnn":
        for flag, value in (("--channels", args.cnn_channels), ("--length", args.cnn_length),
                            ("--overlap", args.cnn_overlap),
                            ("--normalization", args.cnn_normalization),
                            ("--target-fs", args.cnn_target_fs),
                            ("--samples-per-rev", args.cnn_samples_per_rev),
                            ("--highpass-hz", args.cnn_highpass_hz),
                            ("--config", args.cnn_config),
                            ("--epochs", epochs)):
            if value is not None:
                argv += [flag, str(value)]
    elif method == "envelope" and args.envelope_channels:
        argv += ["--channels", args.envelope_channels]
    elif method.startswith("features"):
        for flag, value in (("--channels", args.features_channels),
                            ("--config", args.features_config)):
            if value is not None:
                argv += [flag, value]
    return argv


def cnn_epochs(dataset: Path, out: Path, args: argparse.Namespace) -> int | None:
    """--epochs, lowered to what --max-minutes allows at the seconds per epoch of a
    previous CNN run in out (or of a one-epoch probe)."""
    if args.max_minutes is None:
        return args.epochs
    per_epoch = None
    for previous in (out / "runs" / "cnn", out / "runs" / "cnn-probe"):
        if (previous / METHOD_FILE).is_file():
            trained = json.loads((previous / METHOD_FILE).read_text())["trained_on"]
            per_epoch = trained["train_seconds"] / trained["epochs"]
            break
    if per_epoch is None:
        probe = out / "runs" / "cnn-probe"
        _cli(train_argv("cnn", dataset, probe, args, 1))
        trained = json.loads((probe / METHOD_FILE).read_text())["trained_on"]
        per_epoch = trained["train_seconds"]
    allowed = max(1, int(args.max_minutes * 60 // per_epoch))
    epochs = allowed if args.epochs is None else min(args.epochs, allowed)
    print(f"cnn: {per_epoch:.0f} s per epoch; --max-minutes {args.max_minutes:g} -> "
          f"at most {epochs} epochs")
    return epochs


def train(method: str, dataset: Path, out: Path, args: argparse.Namespace) -> dict:
    """Train (or reuse) the run folder of one method; returns its trained_on."""
    rundir = out / "runs" / method
    if not (args.reuse and (rundir / METHOD_FILE).is_file()):
        epochs = cnn_epochs(dataset, out, args) if method == "cnn" else None
        _cli(train_argv(method, dataset, rundir, args, epochs))
    return json.loads((rundir / METHOD_FILE).read_text())["trained_on"]


# --------------------------------------------------------------------------- evaluation


def evaluate(method: str, dataset: Path, out: Path, split: str, reuse: bool, tag: str) -> dict:
    """Run ``diagnostics evaluate`` into RUNDIR/eval-<split><tag> (or reuse its output);
    returns metrics.json with the seconds it took and the per-window predictions."""
    rundir = out / "runs" / method
    folder = rundir / f"eval-{split}{tag}"
    timing = folder / "bench_timing.json"
    if not (reuse and timing.is_file()):
        start = time.perf_counter()
        _cli(["evaluate", str(rundir), str(dataset), "--split", split, "--out", str(folder)])
        timing.write_text(json.dumps({"seconds": time.perf_counter() - start}) + "\n")
    report = json.loads((folder / "metrics.json").read_text())
    report["eval_seconds"] = json.loads(timing.read_text())["seconds"]
    report["predictions"] = pd.read_csv(folder / "predictions.csv")
    return report


def compute_speed(method: str, dataset: Path, out: Path, split: str) -> float:
    """Windows per second of the method's scoring alone, over an evenly spaced sample
    of up to COMPUTE_SAMPLE windows of the split held in memory."""
    model = load_method(out / "runs" / method)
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


def accuracy_checks(summary: dict, methods: list[str], scope: str) -> list:
    """(text, pass) of the CNN's accuracy targets on one scope (windows)."""
    if "cnn" not in methods:
        return []
    cnn = summary["methods"]["cnn"]["windows"][scope]
    checks = [(f"CNN >= 99 % at SNR >= 0 dB ({scope}): {pct(cnn['>=0 dB'])} %",
               cnn[">=0 dB"] >= TARGETS["cnn_high_snr"])]
    if "-6 dB" in cnn:
        checks.append((f"CNN >= 90 % at -6 dB ({scope}): {pct(cnn['-6 dB'])} %",
                       cnn["-6 dB"] >= TARGETS["cnn_minus6"]))
    baselines = [m for m in methods if m != "cnn"]
    for label in (g for g in cnn if g.endswith(" dB") and not g.startswith(">=")
                  and float(g.split()[0]) < 0):
        if not baselines:
            checks.append((f"CNN ahead of every baseline at {label}: no baseline run", None))
            continue
        best = max((summary["methods"][m]["windows"][scope][label], m) for m in baselines)
        checks.append((f"CNN ahead of every baseline at {label} ({scope}): {pct(cnn[label])} % "
                       f"vs best baseline {best[1]} {pct(best[0])} %", cnn[label] > best[0]))
    return checks


def summarize(methods: list[str], reports: dict, trained: dict, speeds: dict,
              split: str) -> dict:
    """Print the tables and the targets; returns the figures as a dict."""
    summary: dict = {"split": split, "methods": {m: {} for m in methods}}
    levels = {m: {"windows": reports[m]["predictions"],
                  "records": record_level(reports[m]["predictions"])} for m in methods}
    for scope, keep in SCOPES:
        accuracy_table(levels, methods, "windows", scope, keep, split, summary)
    accuracy_table(levels, methods, "records", "whole split", SCOPES[-1][1], split, summary)
    for scope, keep in (SCOPES[0], SCOPES[2]):
        class_width_table(levels, methods, scope, keep, split, summary)

    print("\ntiming (this machine's cores)")
    print(f"{'method':>16} {'train s':>9} {'eval s':>8} {'win/s e2e':>10} {'win/s compute':>14}")
    for m in methods:
        n = len(levels[m]["windows"])
        e2e = n / reports[m]["eval_seconds"]
        summary["methods"][m]["timing"] = {"train_seconds": trained[m]["train_seconds"],
                                           "eval_seconds": reports[m]["eval_seconds"],
                                           "windows_per_s_end_to_end": e2e,
                                           "windows_per_s_compute": speeds[m]}
        print(f"{m:>16} {trained[m]['train_seconds']:9.1f} {reports[m]['eval_seconds']:8.1f}"
              f" {e2e:10.1f} {speeds[m]:14.1f}")
        options = reports[m]["window"]
        extra = {k: v for k, v in trained[m].items() if k in ("epochs", "best_epoch",
                                                               "val_accuracy", "thresholds_db",
                                                               "train_windows")}
        print(f"{'':>16} " + ", ".join(f"{k} {v}" for k, v in options.items()) + "; "
              + json.dumps(extra))

    print("\ntargets")
    checks = accuracy_checks(summary, methods, SCOPES[0][0]) \
        + accuracy_checks(summary, methods, SCOPES[1][0])
    if "envelope" in methods:
        env = reports["envelope"]
        threshold = trained["envelope"]["thresholds_db"]["inner"]   # fit_summary_
        bpfi = bpfi_figures(env["predictions"], threshold)
        summary["bpfi"] = bpfi
        print(f"envelope: inner threshold {threshold:g} dB; inner-race records, width >= "
              f"{BPFI_MIN_WIDTH_MM:g} mm, SNR >= 0 dB: {bpfi['n_records']}; BPFI found in "
              f"{pct(bpfi['found_rate'])} %, of those within one bin {pct(bpfi['in_bin_of_found'])}"
              f" %; found by width (windows): {bpfi['by_width']}")
        if bpfi["n_records"]:
            checks.append((f"envelope finds BPFI within one bin in >= 95 % of inner records "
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
    summary["targets"] = []
    for text, ok in checks:
        print(f"  {'n/a ' if ok is None else verdict(bool(ok))}  {text}")
        summary["targets"].append({"target": text, "pass": None if ok is None else bool(ok)})
    return summary


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    dataset, out = Path(args.dataset), Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.threads:
        torch.set_num_threads(args.threads)
    ensure_dataset(args.config, dataset, args.regenerate)
    train_view = shard_view(dataset, args.train_every, out)
    test_view = shard_view(dataset, args.test_every, out)
    tag = "" if args.test_every == 1 else f"-every{args.test_every}"
    trained, reports, speeds = {}, {}, {}
    for method in args.methods:
        source = train_view if method in args.train_every_methods else dataset
        trained[method] = train(method, source, out, args)
        reports[method] = evaluate(method, test_view, out, args.eval_split, args.reuse, tag)
        speeds[method] = compute_speed(method, test_view, out, args.eval_split)
    print(f"\nevaluated on {test_view} ({args.eval_split} split); trained on: "
          + ", ".join(f"{m} {trained[m]['dataset']}" for m in args.methods))
    if args.eval_split == "val":
        print("note: the val split chose the envelope's thresholds and the CNN's best epoch; "
              "its figures compare options of one method, not methods")
    if not holds_out_speeds(dataset):
        print(f"note: {dataset} holds no speed out of training; its 'held-out speeds' are the "
              f"speeds above {HELD_OUT_SPEED_HZ:g} Hz, trained on like the others")
    summary = summarize(args.methods, reports, trained, speeds, args.eval_split)
    summary["clean_signal"] = fault_visibility()
    summary["test_dataset"] = str(test_view)
    summary["trained_on"] = {m: trained[m]["dataset"] for m in args.methods}
    path = out / f"summary-{args.eval_split}{tag}.json"
    path.write_text(json.dumps(summary, indent=2, default=str) + "\n")
    print(f"\nsummary: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
