"""Sim-to-real: methods trained on simulated data alone, evaluated on measured
recordings (CWRU by default, or any imported dataset).

    .venv/bin/python benchmarks/bench_sim_to_real.py [--cwru DIR] [--methods envelope cnn]
    .venv/bin/python benchmarks/bench_sim_to_real.py --measured data/mine \
        --sim-config configs/my_rig_like.toml

Generates the sweep of --sim-config (default configs/cwru_like.toml) into
data/<its name> (unless it verifies); takes the measured dataset of --measured (one
that `datagen import table` or `datagen import cwru` wrote), or else imports the
CWRU .mat files of --cwru (default $CWRU_DIR or ../shared/realdata/cwru) into
data/cwru; trains each method on the simulated train split resampled to the lowest
rate of the measured records (thresholds and early stopping on the simulated val
split only), evaluates it on every measured record, and prints per method:
inner-race recall (windows, and records by majority vote), the false alarms on the
normal recordings, the 4-class record accuracy, each method's vote and share of
windows called inner race (and faulty) per measured recording, and for the envelope
method whether BPFI was found in each inner-race recording and its frequency error.
``--options METHOD=FLAGS`` adds ``diagnostics train`` flags for a method (printed
beside its figures); ``--adapt`` also adapts every CNN to the measured records'
windows without their labels (``diagnostics adapt``: batch-norm statistics) and
reports it beside the simulation-only one; ``--figures DIR`` also draws every
method's vote on every recording into ``DIR/sim-to-real-<sweep>.png``
(benchmarks/figures.py), with this command along its foot. The sweep should hold the
measured machine's bearings at its speeds and rates, as configs/cwru_like.toml does
CWRU's.

Goals, for the best learned method (not the envelope, which learns three
thresholds): every inner-race recording flagged, at most 5 % of the healthy windows
called faulty, at least 7 of 8 recordings right in 4 classes (the share 7/8 on
another measured dataset).
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import sys

import pandas as pd

from figures import command_line, figures_folder, sim_to_real
from method_options import add_options_argument, method_flags

REPO = Path(__file__).resolve().parent.parent
# Every method works at one rate, the lowest of the measured recordings (12 kHz for
# CWRU), so that a window lasts as long at 12 and at 48 kHz. On CWRU the simulated
# val split prefers it: the envelope's record macro-F1 0.917 against 0.881 at the
# records' own rates, the random forest's window accuracy 0.990 against 0.945 (the
# CNN needs one rate).


def _run(argv: list[str], entry) -> None:
    code = entry(argv)
    if code:
        sys.exit(f"failed ({code}): {' '.join(argv)}")


def _measured(args: argparse.Namespace, out: Path, datagen_main) -> Path:
    """The measured dataset: --measured as it is, else the CWRU files imported."""
    from datagen.dataset import DatasetError, verify
    if args.measured:
        try:
            problems = verify(args.measured)
        except DatasetError as err:
            sys.exit(f"--measured {args.measured}: {err}")
        if problems:
            sys.exit(f"--measured {args.measured}: {problems[0]}")
        return Path(args.measured)
    mats = sorted(Path(args.cwru).glob("*.mat"))
    if not mats:
        sys.exit(f"{args.cwru}: no CWRU .mat files")
    real = out / "cwru"
    _run(["import", "cwru", *map(str, mats), "--out", str(real), "--overwrite"], datagen_main)
    return real


def main() -> None:
    from datagen.cli.main import main as datagen_main
    from datagen.dataset import DatasetError, open_dataset, verify
    from diagnostics.cli import main as diagnostics_main
    from diagnostics.methods import METHODS
    from diagnostics.evaluation.findings import bpfi_found

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--measured", metavar="DIR",
                        help="an imported dataset to evaluate on (default: the CWRU files of "
                             "--cwru, imported into OUT/cwru)")
    parser.add_argument("--cwru", default=os.environ.get("CWRU_DIR",
                                                         REPO.parent / "shared/realdata/cwru"))
    parser.add_argument("--sim-config", default=str(REPO / "configs/cwru_like.toml"),
                        help="the sweep the methods are trained on")
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    parser.add_argument("--out", default=str(REPO / "data"))
    add_options_argument(parser, "diagnostics train flags for one method")
    parser.add_argument("--adapt", action="store_true",
                        help="also adapt each CNN to the measured windows, labels unread")
    parser.add_argument("--figures", metavar="DIR",
                        help="also write the figure (PNG) here, e.g. docs/figures")
    args = parser.parse_args()
    flags = method_flags(parser, args.options, METHODS)
    figures = figures_folder(parser, args.figures)
    out = Path(args.out)
    sim, runs = out / Path(args.sim_config).stem, out / "s2r"

    try:
        fresh = bool(verify(sim))
    except DatasetError:
        fresh = True
    if fresh:
        _run(["generate", args.sim_config, "--out", str(sim), "--overwrite", "--no-progress"],
             datagen_main)
    real = _measured(args, out, datagen_main)
    target_fs = open_dataset(real).read(columns=["fs"])["fs"].min()

    rows, bpfi_rows, recordings = [], [], []
    for name in args.methods:
        _run(["train", str(sim), "--method", name, "--out", str(runs / name), "--overwrite",
              "--target-fs", f"{target_fs:g}", *flags.get(name, [])], diagnostics_main)
        variants = [(name, runs / name)]
        if args.adapt and name == "cnn":
            _run(["adapt", str(runs / name), str(real), "--out", str(runs / f"{name}-adapted"),
                  "--overwrite"], diagnostics_main)
            variants.append((f"{name} adapted", runs / f"{name}-adapted"))
        for label, rundir in variants:
            evaluation = rundir / f"eval-{real.name}"
            _run(["evaluate", str(rundir), str(real), "--out", str(evaluation)],
                 diagnostics_main)
            report = json.loads((evaluation / "metrics.json").read_text())
            rows.append(_summary(label, " ".join(flags.get(name, [])), report))
            recordings += [{"method": label, **r} for r in report.get("recordings", [])]
        if name == "envelope":
            evaluation = runs / name / f"eval-{real.name}"
            threshold = json.loads((runs / name / "method.json").read_text())[
                "fitted"]["thresholds_db"]["inner"]
            windows = pd.read_csv(evaluation / "predictions.csv")
            # per recording: the records cut from one recording share its run_id
            for recording, group in windows[windows["true"] == "inner"].groupby("run_id"):
                error_bins = (group["estimated_fault_hz"] - group["bpfi_hz"]).abs() / group["bin_hz"]
                found = bpfi_found(group, threshold, group["fault_location"])
                bpfi_rows.append({"recording": recording, "BPFI (Hz)": group["bpfi_hz"].iloc[0],
                                  "windows found": f"{found.sum()}/{len(group)}",
                                  "median error (bins)": error_bins[found].median(),
                                  "bin (Hz)": group["bin_hz"].iloc[0]})

    pd.set_option("display.width", 160)
    print(f"\nMethods trained on {sim} only (thresholds on its val split, at "
          f"{target_fs:g} Hz), evaluated on every record of {real}:")
    table = pd.DataFrame(rows)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    if recordings:
        print("\nPer measured recording: the vote of its windows (the share called inner "
              "race / faulty):")
        votes = pd.DataFrame(recordings)
        votes["cell"] = [f"{v} ({i:.2f}/{f:.2f})" for v, i, f in
                         zip(votes["vote"], votes["inner_share"], votes["faulty_share"])]
        print(votes.pivot(index=["record_id", "true"], columns="method", values="cell")
              [table["method"]].to_string())
    if recordings and figures:
        figure = sim_to_real(recordings, list(table["method"]),
                             figures / f"sim-to-real-{sim.name}.png",
                             f"{command_line()}   (every measured record; seed 0)")
        print(f"figure: {figure}")
    if bpfi_rows:
        print("\nEnvelope method, inner-race recordings:")
        print(pd.DataFrame(bpfi_rows).to_string(index=False, float_format=lambda v: f"{v:.2f}"))
    flagged = (table["inner recall (records)"] == 1.0) & (
        table["normal false alarms (windows)"] <= 0.05)
    for what, goal in (("flag every inner-race recording, <= 5 % false alarms on normal",
                        flagged),
                       ("and >= 7/8 of the recordings right in 4 classes",
                        flagged & (table["record accuracy, 4 classes"] >= 7 / 8))):
        learned = table[goal & (table["method"] != "envelope")]
        print(f"goal ({what}), by a learned method: "
              + ("PASS by " + ", ".join(learned["method"]) if len(learned) else "FAIL")
              + ("; met by the envelope" if (goal & (table["method"] == "envelope")).any()
                 else ""))


def _summary(label: str, options: str, report: dict) -> dict:
    """One method's row of the printed table, from its metrics.json."""
    alarms = report["alarms"]
    return {"method": label, "options": options or "defaults",
            "inner recall (windows)": alarms["windows"]["inner_recall"],
            "inner recall (records)": alarms["records"]["inner_recall"],
            "normal false alarms (windows)": alarms["windows"]["normal_false_alarm_rate"],
            "normal as inner (windows)": alarms["windows"]["normal_as_inner_rate"],
            "record accuracy, 4 classes": report["records"]["overall"]["accuracy"]}


if __name__ == "__main__":
    main()
