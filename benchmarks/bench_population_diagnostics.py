"""Every method trained on the population's machines, chosen on its validation machines,
judged on its held-out ones (configs/population.toml; benchmarks/bench_population.py
generates it), against the targets of the learned envelope analysis:

- on the held-out machines, faults >= 0.2 mm with the healthy windows: at SNR >= 0 dB
  inner-race recall >= 95 % and 4-class window accuracy >= 90 % with at most 5 % of the
  healthy windows called faulty; at -6 dB >= 90 % and >= 85 %;
- on the held-out faults that add at least the healthy machine's response
  (runs.parquet's fault_contribution_db >= 0 dB) at SNR >= 0 dB, inner-race recall
  >= 95 % with at most 5 % of the healthy windows called faulty ("supported");
- a detection limit at every SNR >= -6 dB for every method, the best learned method's at
  or below the envelope's;
- each learned method trained in at most 20 minutes on 2 cores.

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python benchmarks/bench_population_diagnostics.py \\
        [--dataset data/population] [--methods envelope,features-rf] [--seeds 0,1,2] \\
        [--options "features-rf=--config configs/bench/linemap.toml"] [--eval-split test]

Each (method, seed) is trained with ``diagnostics train`` and evaluated with
``diagnostics evaluate`` into OUT/runs/<method>-seed<N> (``--reuse`` keeps finished
ones); the figures per seed and their spread are printed and written to
OUT/summary-<split>.json. ``--eval-split val`` judges on the validation machines, to
choose options without looking at the test machines.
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

from method_options import add_options_argument, method_flags

REPO = Path(__file__).resolve().parent.parent
MIN_WIDTH_MM = 0.2
TARGETS = {">=0 dB": {"inner_recall": 0.95, "accuracy": 0.90},
           "-6 dB": {"inner_recall": 0.90, "accuracy": 0.85},
           # the faults that add at least the healthy response (fault_contribution_db >= 0)
           "supported": {"inner_recall": 0.95, "accuracy": 0.0}}
MAX_FALSE_ALARMS = 0.05
MAX_TRAIN_MINUTES = 20.0
LEARNED = ("features-rf", "features-linear", "cnn", "cnn-linemap")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", type=Path, default=REPO / "data" / "population")
    parser.add_argument("--out", type=Path, default=REPO / "data" / "bench-population")
    parser.add_argument("--methods", default="envelope,features-rf,features-linear,cnn")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--eval-split", default="test", choices=("val", "test"))
    parser.add_argument("--reuse", action="store_true", help="keep finished runs")
    add_options_argument(parser, "extra diagnostics train flags for one method")
    args = parser.parse_args(argv)
    args.flags = method_flags(parser, args.options, args.methods.split(","))
    return args


def diagnostics(argv: list[str]) -> None:
    from diagnostics.cli import main
    code = main(argv)
    if code != 0:
        raise SystemExit(f"diagnostics {' '.join(argv)}: exit {code}")


def run(method: str, seed: int, args) -> tuple[Path, float]:
    """Train (unless reused) and evaluate one method at one seed; (its evaluation
    folder, training minutes)."""
    rundir = args.out / "runs" / f"{method}-seed{seed}"
    evaluation = rundir / f"eval-{args.eval_split}"
    if not (args.reuse and (rundir / "method.json").is_file()):
        start = time.perf_counter()
        diagnostics(["train", str(args.dataset), "--method", method, "--out", str(rundir),
                     "--seed", str(seed), "--overwrite",
                     *args.flags.get(method, [])])
        (rundir / "train_minutes.txt").write_text(f"{(time.perf_counter() - start) / 60:.3f}\n")
    if not (args.reuse and (evaluation / "metrics.json").is_file()):
        diagnostics(["evaluate", str(rundir), str(args.dataset), "--split", args.eval_split,
                     "--out", str(evaluation)])
    minutes = float((rundir / "train_minutes.txt").read_text()) \
        if (rundir / "train_minutes.txt").is_file() else float("nan")
    return evaluation, minutes


def scope_figures(predictions: pd.DataFrame, contribution_db: pd.Series) -> dict:
    """Per scope, on the healthy windows and the faults >= MIN_WIDTH_MM at SNR >= 0 dB
    and at -6 dB, and on the faults whose run's contribution_db (by run_id) is at
    least 0 dB at SNR >= 0 dB ("supported"): inner-race recall, 4-class accuracy and
    the share of healthy windows called faulty."""
    healthy = predictions["true"] == "normal"
    wide = healthy | (predictions["fault_width_mm"] >= MIN_WIDTH_MM)
    supported = healthy | (predictions["run_id"].map(contribution_db) >= 0.0)
    snr = predictions["snr_db"].astype(float)
    out = {}
    for label, keep in ((">=0 dB", wide & (snr >= 0)), ("-6 dB", wide & np.isclose(snr, -6.0)),
                        ("supported", supported & (snr >= 0))):
        part = predictions[keep]
        inner = part["true"] == "inner"
        healthy = part["true"] == "normal"
        out[label] = {
            "n": int(len(part)),
            "accuracy": float((part["true"] == part["predicted"]).mean()) if len(part) else None,
            "inner_recall": float((part.loc[inner, "predicted"] == "inner").mean())
            if inner.any() else None,
            "false_alarms": float((part.loc[healthy, "predicted"] != "normal").mean())
            if healthy.any() else None}
    return out


def limits(report: dict) -> dict:
    """The detection limit (mm) of each SNR, None where not reached."""
    return {str(row["snr_db"]): row.get("limit_width_mm")
            for row in report.get("detection_limits", {}).get("by_snr", [])}


def figures(evaluation: Path, minutes: float, contribution_db: pd.Series) -> dict:
    report = json.loads((evaluation / "metrics.json").read_text())
    predictions = pd.read_csv(evaluation / "predictions.csv")
    detection = report.get("detection", {})
    return {"scopes": scope_figures(predictions, contribution_db), "limits": limits(report),
            "auc": detection.get("auc"), "train_minutes": minutes,
            "auc_by_snr": {str(r["snr_db"]): r["auc"] for r in detection.get("by_snr", [])}}


def limit_checks(found: dict) -> list[tuple[str, bool]]:
    """At each SNR >= -6 dB, the best learned method's detection limit (its worst over
    the seeds) at or below the envelope's; none where either is missing."""
    learned = [m for m in found if m in LEARNED]
    if "envelope" not in found or not learned:
        return []
    worst = {m: {} for m in found}
    for method, by_seed in found.items():
        for f in by_seed.values():
            for snr, limit in f["limits"].items():
                if snr != "inf" and float(snr) >= -6:
                    value = math.inf if limit is None else limit
                    worst[method][snr] = max(worst[method].get(snr, 0.0), value)
    checks = []
    for snr, envelope in sorted(worst["envelope"].items(), key=lambda kv: -float(kv[0])):
        best = min(learned, key=lambda m: worst[m].get(snr, math.inf))
        limit = worst[best].get(snr, math.inf)
        checks.append((f"{float(snr):g} dB: the best learned method's detection limit ({best}: "
                       f"{limit:.3g} mm) at or below the envelope's ({envelope:.3g} mm)",
                       math.isfinite(limit) and limit <= envelope))
    return checks


def pct(value) -> str:
    return "  n/a" if value is None else f"{100 * value:5.1f}"


def spread(values: list) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "n/a"
    return (f"{100 * np.mean(values):.1f} % (min {100 * min(values):.1f}, max "
            f"{100 * max(values):.1f}, {len(values)} seeds)")


def main(argv=None) -> int:
    args = parse_args(argv)
    methods = args.methods.split(",")
    seeds = [int(s) for s in args.seeds.split(",")]
    from datagen.dataset import read_runs
    contribution_db = read_runs(args.dataset).set_index("run_id")["fault_contribution_db"]
    found: dict = {}
    for method in methods:
        for seed in (seeds if method in LEARNED else seeds[:1]):
            evaluation, minutes = run(method, seed, args)
            found.setdefault(method, {})[seed] = figures(evaluation, minutes, contribution_db)
    print(f"\n{args.dataset.name}, {args.eval_split} split (machines never trained on); "
          f"faults >= {MIN_WIDTH_MM:g} mm and the healthy windows")
    print(f"{'method':>16} {'seed':>4} {'scope':>7} {'n':>6} {'acc %':>6} {'inner %':>8} "
          f"{'false al. %':>11} {'AUC':>6}  limits (mm) by SNR")
    checks = []
    for method, by_seed in found.items():
        for seed, f in by_seed.items():
            for label, s in f["scopes"].items():
                print(f"{method:>16} {seed:>4} {label:>7} {s['n']:6d} {pct(s['accuracy']):>6} "
                      f"{pct(s['inner_recall']):>8} {pct(s['false_alarms']):>11} "
                      f"{(f['auc'] or float('nan')):6.3f}  " + (json.dumps(f["limits"])
                                                              if label == ">=0 dB" else ""))
        for label, want in TARGETS.items():
            accs = [f["scopes"][label]["accuracy"] for f in by_seed.values()]
            inner = [f["scopes"][label]["inner_recall"] for f in by_seed.values()]
            alarms = [f["scopes"][label]["false_alarms"] for f in by_seed.values()]
            ok = all(a is not None and a >= want["accuracy"] for a in accs) and all(
                r is not None and r >= want["inner_recall"] for r in inner) and all(
                fa is not None and fa <= MAX_FALSE_ALARMS for fa in alarms)
            checks.append((f"{method} {label}: inner {spread(inner)}, 4-class {spread(accs)}, "
                           f"healthy called faulty {spread(alarms)} (targets "
                           f"{100 * want['inner_recall']:g} / {100 * want['accuracy']:g} / <= "
                           f"{100 * MAX_FALSE_ALARMS:g} %)", ok))
        reached = [all(v is not None for k, v in f["limits"].items()
                       if k != "inf" and float(k) >= -6) for f in by_seed.values()]
        checks.append((f"{method}: a detection limit at every SNR >= -6 dB", all(reached)))
        if method in LEARNED:
            worst = max(f["train_minutes"] for f in by_seed.values())
            checks.append((f"{method} trains in at most {MAX_TRAIN_MINUTES:g} min: "
                           f"{worst:.1f} min at most", worst <= MAX_TRAIN_MINUTES))
    checks += limit_checks(found)
    print("\ntargets")
    for text, ok in checks:
        print(f"  {'PASS' if ok else 'FAIL'}  {text}")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"summary-{args.eval_split}.json"
    path.write_text(json.dumps({"dataset": str(args.dataset), "split": args.eval_split,
                                "figures": found, "targets": [
                                    {"target": t, "pass": bool(ok)} for t, ok in checks]},
                               indent=2, default=str) + "\n")
    print(f"\nsummary: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
