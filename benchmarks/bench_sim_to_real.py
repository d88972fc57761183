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
inner-race recall (windows, and recordings by their windows' majority vote), the
false alarms on the normal recordings' windows, the 4-class recording accuracy, each method's vote and share of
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

One model for several measured machines (the population's recipe):

    .venv/bin/python benchmarks/bench_sim_to_real.py --dataset data/population \
        --measured data/cwru --measured data/hitsm_mfs --target-fs 12000 --seeds 0,1,2

trains each method once per seed on --dataset (already generated), evaluates it on
every --measured dataset and prints, per measured dataset, each method's figures per
seed and their range, then the population's sim-to-real targets: for every method,
every inner-race recording flagged (recordings called inner race by their windows'
majority), at most 5 % of the healthy windows called faulty, and 4-class recording
accuracy at least the envelope's, at every seed.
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


def _verified(option: str, path: str) -> Path:
    """A dataset folder that verifies, or an exit naming the option and the problem."""
    from datagen.dataset import DatasetError, verify
    try:
        problems = verify(path)
    except DatasetError as err:
        sys.exit(f"{option} {path}: {err}")
    if problems:
        sys.exit(f"{option} {path}: {problems[0]}")
    return Path(path)


def _measured(args: argparse.Namespace, out: Path, datagen_main) -> list[Path]:
    """The measured datasets: each --measured as it is, else the CWRU files imported."""
    if args.measured:
        return [_verified("--measured", path) for path in args.measured]
    mats = sorted(Path(args.cwru).glob("*.mat"))
    if not mats:
        sys.exit(f"{args.cwru}: no CWRU .mat files")
    real = out / "cwru"
    _run(["import", "cwru", *map(str, mats), "--out", str(real), "--overwrite"], datagen_main)
    return [real]


def _simulated(args: argparse.Namespace, out: Path, datagen_main) -> Path:
    """The simulated dataset: --dataset as it is, else --sim-config generated into OUT
    (unless it is there and verifies)."""
    from datagen.dataset import DatasetError, verify
    if args.dataset:
        return _verified("--dataset", args.dataset)
    sim = out / Path(args.sim_config).stem
    try:
        fresh = bool(verify(sim))
    except DatasetError:
        fresh = True
    if fresh:
        _run(["generate", args.sim_config, "--out", str(sim), "--overwrite", "--no-progress"],
             datagen_main)
    return sim


def _seeds(parser: argparse.ArgumentParser, text: str) -> list[int]:
    try:
        return [int(seed) for seed in text.split(",")]
    except ValueError:
        parser.error(f"--seeds {text!r}: expected integers separated by commas")


def main() -> None:
    from datagen.cli.main import main as datagen_main
    from datagen.dataset import open_dataset
    from diagnostics.cli import main as diagnostics_main
    from diagnostics.methods import METHODS
    from diagnostics.evaluation.findings import bpfi_found

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--measured", metavar="DIR", action="append",
                        help="an imported dataset to evaluate on, repeatable (default: the "
                             "CWRU files of --cwru, imported into OUT/cwru)")
    parser.add_argument("--dataset", metavar="DIR",
                        help="a simulated dataset already generated, instead of --sim-config")
    parser.add_argument("--target-fs", type=float,
                        help="the rate every method works at (default: the lowest of the "
                             "measured records)")
    parser.add_argument("--seeds", default="0", help="training seeds, comma-separated")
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
    seeds = _seeds(parser, args.seeds)
    out = Path(args.out)
    sim = _simulated(args, out, datagen_main)
    runs = out / "s2r" / sim.name
    reals = _measured(args, out, datagen_main)
    target_fs = args.target_fs or min(
        open_dataset(real).read(columns=["fs"])["fs"].min() for real in reals)

    rows, bpfi_rows, recordings = [], [], []
    for name in args.methods:
        for seed in seeds:
            rundir = runs / f"{name}-seed{seed}"
            _run(["train", str(sim), "--method", name, "--out", str(rundir), "--overwrite",
                  "--target-fs", f"{target_fs:g}", "--seed", str(seed),
                  *flags.get(name, [])], diagnostics_main)
            for real in reals:
                variants = [(name, rundir)]
                if args.adapt and name == "cnn":
                    adapted = rundir.with_name(f"{rundir.name}-adapted-{real.name}")
                    _run(["adapt", str(rundir), str(real), "--out", str(adapted),
                          "--overwrite"], diagnostics_main)
                    variants.append((f"{name} adapted", adapted))
                for label, folder in variants:
                    evaluation = folder / f"eval-{real.name}"
                    _run(["evaluate", str(folder), str(real), "--out", str(evaluation)],
                         diagnostics_main)
                    report = json.loads((evaluation / "metrics.json").read_text())
                    rows.append({"measured": real.name, "seed": seed,
                                 **_summary(label, " ".join(flags.get(name, [])), report)})
                    recordings += [{"measured": real.name, "seed": seed, "method": label, **r}
                                   for r in report.get("recordings", [])]
                if name == "envelope":
                    bpfi_rows += _bpfi_rows(rundir, rundir / f"eval-{real.name}", real.name,
                                            seed, bpfi_found)

    pd.set_option("display.width", 160)
    table = pd.DataFrame(rows)
    print(f"\nMethods trained on {sim} only (thresholds on its val split, at "
          f"{target_fs:g} Hz, seeds {args.seeds}), evaluated on every record of "
          + ", ".join(map(str, reals)) + ":")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    if len(seeds) > 1:
        print("\nOver the seeds (min-max):")
        print(_spread(table).to_string())
    if recordings:
        print("\nPer measured recording: the vote of its windows (the share called inner "
              "race / faulty):")
        votes = pd.DataFrame(recordings)
        votes["cell"] = [f"{v} ({i:.2f}/{f:.2f})" for v, i, f in
                         zip(votes["vote"], votes["inner_share"], votes["faulty_share"])]
        votes["column"] = [f"{m} s{seed}" for m, seed in zip(votes["method"], votes["seed"])]
        print(votes.pivot(index=["measured", "recording", "true"], columns="column",
                          values="cell").to_string())
    if recordings and figures:
        first = votes[votes["seed"] == seeds[0]]
        for real in reals:
            figure = sim_to_real(first[first["measured"] == real.name].to_dict("records"),
                                 list(dict.fromkeys(table["method"])),
                                 figures / f"sim-to-real-{sim.name}-{real.name}.png",
                                 f"{command_line()}   (every measured record; seed {seeds[0]})")
            print(f"figure: {figure}")
    if bpfi_rows:
        print("\nEnvelope method, inner-race recordings:")
        print(pd.DataFrame(bpfi_rows).to_string(index=False, float_format=lambda v: f"{v:.2f}"))
    for real in reals:
        _goals(table[table["measured"] == real.name], real.name)


def _bpfi_rows(rundir: Path, evaluation: Path, measured: str, seed: int, bpfi_found) -> list:
    """The envelope's BPFI finding per inner-race recording: windows found, frequency error."""
    threshold = json.loads((rundir / "method.json").read_text())[
        "fitted"]["thresholds_db"]["inner"]
    windows = pd.read_csv(evaluation / "predictions.csv")
    rows = []
    # per recording: the records cut from one recording share its run_id
    for recording, group in windows[windows["true"] == "inner"].groupby("run_id"):
        error_bins = (group["estimated_fault_hz"] - group["bpfi_hz"]).abs() / group["bin_hz"]
        found = bpfi_found(group, threshold, group["fault_location"])
        rows.append({"measured": measured, "seed": seed, "recording": recording,
                     "BPFI (Hz)": group["bpfi_hz"].iloc[0],
                     "windows found": f"{found.sum()}/{len(group)}",
                     "median error (bins)": error_bins[found].median(),
                     "bin (Hz)": group["bin_hz"].iloc[0]})
    return rows


FIGURES = ["inner recall (records)", "normal false alarms (windows)",
           "record accuracy, 4 classes"]


def _spread(table: pd.DataFrame) -> pd.DataFrame:
    """Each figure's min-max over the seeds, per measured dataset and method."""
    grouped = table.groupby(["measured", "method"], sort=False)[FIGURES]
    low, high = grouped.min(), grouped.max()
    return pd.DataFrame({c: [f"{a:.3f}-{b:.3f}" for a, b in zip(low[c], high[c])]
                         for c in FIGURES}, index=low.index)


def _goals(table: pd.DataFrame, measured: str) -> None:
    """The goals on one measured dataset: at every seed, every inner-race recording
    flagged with at most 5 % false alarms on the healthy windows (and 7/8 right in 4
    classes, the CWRU bench's goal), and 4-class accuracy at least the envelope's."""
    flagged = (table["inner recall (records)"] == 1.0) & (
        table["normal false alarms (windows)"] <= 0.05)
    envelope = table[table["method"] == "envelope"].groupby("seed")[
        "record accuracy, 4 classes"].max()
    at_least = table["record accuracy, 4 classes"] >= table["seed"].map(envelope).fillna(0.0)
    for what, goal in (("flag every inner-race recording, <= 5 % false alarms on normal",
                        flagged),
                       ("and >= 7/8 of the recordings right in 4 classes",
                        flagged & (table["record accuracy, 4 classes"] >= 7 / 8)),
                       ("and 4-class accuracy at least the envelope's", flagged & at_least)):
        every_seed = goal.groupby(table["method"]).all()
        learned = [m for m, ok in every_seed.items() if ok and m != "envelope"]
        missed = [m for m, ok in every_seed.items() if not ok]
        print(f"{measured}: goal ({what}), at every seed: "
              + ("PASS by " + ", ".join(learned) if learned else "no learned method")
              + (f"; missed by {', '.join(missed)}" if missed else ""))


def _summary(label: str, options: str, report: dict) -> dict:
    """One method's row of the printed table, from its metrics.json: window figures,
    and per measured recording (``recordings``, each voted by all its windows) the
    inner-race recordings flagged and the 4-class recording accuracy."""
    alarms, votes = report["alarms"], report["recordings"]
    inner = [v for v in votes if v["true"] == "inner"]
    flagged = sum(v["vote"] == "inner" for v in inner)
    return {"method": label, "options": options or "defaults",
            "inner recall (windows)": alarms["windows"]["inner_recall"],
            "inner recordings flagged": f"{flagged}/{len(inner)}",
            "inner recall (records)": flagged / len(inner) if inner else float("nan"),
            "normal false alarms (windows)": alarms["windows"]["normal_false_alarm_rate"],
            "normal as inner (windows)": alarms["windows"]["normal_as_inner_rate"],
            "record accuracy, 4 classes": sum(v["vote"] == v["true"] for v in votes) / len(votes)}


if __name__ == "__main__":
    main()
