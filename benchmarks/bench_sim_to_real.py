"""Sim-to-real: methods trained on simulated data alone (configs/cwru_like.toml),
evaluated on measured CWRU recordings.

    .venv/bin/python benchmarks/bench_sim_to_real.py [--cwru DIR] [--methods envelope cnn]

Generates data/cwru_like (unless it verifies), imports the CWRU .mat files of
--cwru (default $CWRU_DIR or ../shared/realdata/cwru) into data/cwru, trains each
method on the simulated train split resampled to 12 kHz (thresholds and early
stopping on the simulated val split only), evaluates it on every CWRU record, and prints per
method: inner-race recall (windows, and records by majority vote), the false
alarms on the normal recordings, and for the envelope method whether BPFI was
found in each inner-race recording and its frequency error.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import sys

import pandas as pd

REPO = Path(__file__).resolve().parent.parent
# Every method works at one rate, the lowest of the recordings, so that a window
# lasts as long at 12 and at 48 kHz. The simulated val split prefers it: the
# envelope's record macro-F1 0.917 against 0.881 at the records' own rates, the
# random forest's window accuracy 0.990 against 0.945 (the CNN needs one rate).
TARGET_FS_HZ = 12000


def _run(argv: list[str], entry) -> None:
    code = entry(argv)
    if code:
        sys.exit(f"failed ({code}): {' '.join(argv)}")


def main() -> None:
    from datagen.cli import main as datagen_main
    from datagen.dataset import DatasetError, verify
    from diagnostics.cli import main as diagnostics_main
    from diagnostics.methods import METHODS
    from diagnostics.methods.envelope import bpfi_found

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cwru", default=os.environ.get("CWRU_DIR",
                                                         REPO.parent / "shared/realdata/cwru"))
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    parser.add_argument("--out", default=str(REPO / "data"))
    parser.add_argument("--epochs", type=int, default=15, help="cnn: at most this many epochs")
    args = parser.parse_args()
    out = Path(args.out)
    sim, real, runs = out / "cwru_like", out / "cwru", out / "s2r"

    try:
        fresh = bool(verify(sim))
    except DatasetError:
        fresh = True
    if fresh:
        _run(["generate", str(REPO / "configs/cwru_like.toml"), "--out", str(sim), "--overwrite",
              "--no-progress"], datagen_main)
    mats = sorted(Path(args.cwru).glob("*.mat"))
    if not mats:
        sys.exit(f"{args.cwru}: no CWRU .mat files")
    _run(["import", "cwru", *map(str, mats), "--out", str(real), "--overwrite"], datagen_main)

    rows, bpfi_rows = [], []
    for name in args.methods:
        extra = ["--epochs", str(args.epochs)] if name == "cnn" else []
        _run(["train", str(sim), "--method", name, "--out", str(runs / name), "--overwrite",
              "--target-fs", str(TARGET_FS_HZ), *extra], diagnostics_main)
        evaluation = runs / name / "eval-cwru"
        _run(["evaluate", str(runs / name), str(real), "--out", str(evaluation)], diagnostics_main)
        report = json.loads((evaluation / "metrics.json").read_text())
        alarms = report["alarms"]
        rows.append({"method": name,
                     "inner recall (windows)": alarms["windows"]["inner_recall"],
                     "inner recall (records)": alarms["records"]["inner_recall"],
                     "normal false alarms (windows)": alarms["windows"]["normal_false_alarm_rate"],
                     "normal as inner (windows)": alarms["windows"]["normal_as_inner_rate"],
                     "record accuracy, 4 classes": report["records"]["overall"]["accuracy"]})
        if name == "envelope":
            threshold = json.loads((runs / name / "method.json").read_text())[
                "fitted"]["thresholds_db"]["inner"]
            windows = pd.read_csv(evaluation / "predictions.csv")
            for record_id, group in windows[windows["true"] == "inner"].groupby("record_id"):
                error_bins = (group["estimated_fault_hz"] - group["bpfi_hz"]).abs() / group["bin_hz"]
                found = bpfi_found(group, threshold, group["fault_location"])
                bpfi_rows.append({"record": record_id, "BPFI (Hz)": group["bpfi_hz"].iloc[0],
                                  "windows found": f"{found.sum()}/{len(group)}",
                                  "median error (bins)": error_bins[found].median(),
                                  "bin (Hz)": group["bin_hz"].iloc[0]})

    pd.set_option("display.width", 160)
    print("\nMethods trained on data/cwru_like only (thresholds on its val split), "
          "evaluated on every CWRU record:")
    table = pd.DataFrame(rows)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    if bpfi_rows:
        print("\nEnvelope method, inner-race recordings:")
        print(pd.DataFrame(bpfi_rows).to_string(index=False, float_format=lambda v: f"{v:.2f}"))
    goal = table[(table["inner recall (records)"] == 1.0)
                 & (table["normal false alarms (windows)"] <= 0.05)]
    print("\ngoal (flag every inner-race recording, <= 5 % false alarms on normal): "
          + ("PASS by " + ", ".join(goal["method"]) if len(goal) else "FAIL"))


if __name__ == "__main__":
    main()
