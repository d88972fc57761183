"""The ``compare`` command: the realism report of a simulated dataset against measured
ones (datagen.realism, docs/realism.md).

    datagen compare SIM MEASURED... [--out JSON] [--figure PNG] [options]

``add_commands(subparsers)`` adds it to the main CLI (it sets ``func``). A bad option
is a ConfigError (exit 2), a missing or damaged dataset a DatasetError (exit 1), each
one line.
"""
from __future__ import annotations

import argparse
import io
from pathlib import Path

from ..dataset import SPLITS, write_atomic
from .runner import (add_progress_argument, check_figure, check_writable, positive_int,
                     seed_number, wants_progress)


def _positive_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"{text[:40]!r}: expected a positive number")
    return value


def _assignment(text: str) -> tuple[str, str]:
    """``LOCATION=CHANNEL``, or ``CHANNEL`` alone for every location."""
    location, _, channel = text.rpartition("=")
    if not channel.startswith("acc_") or (text.count("=") and not location):
        raise argparse.ArgumentTypeError(f"{text[:60]!r}: expected LOCATION=CHANNEL (e.g. "
                                         "drive_end=acc_FE) or a channel for every location "
                                         "(acc_...)")
    return location or "*", channel


def _check_outputs(args: argparse.Namespace) -> None:
    """The files the command writes, before the statistics are spent on them."""
    if args.out:
        check_writable("--out", Path(args.out), "report")
    if args.figure:
        check_figure("--figure", args.figure, args.out)


def _compare(args: argparse.Namespace) -> None:
    _check_outputs(args)
    from ..realism import compare, report_table, write_realism
    result = compare(args.simulated, args.measured, fs_hz=args.fs, window_s=args.window_s,
                     snr=args.snr, max_records=args.max_records, split=args.split,
                     channels=dict(args.channel), seed=args.seed, workers=args.workers,
                     progress=wants_progress(args))
    print(report_table(result.report, all_statistics=args.all))
    if args.out:
        print(f"report: {write_realism(result.report, args.out)}")
    if args.figure:
        from ..realism.figures import plot_histograms
        figure = io.BytesIO()
        plot_histograms(result.windows, figure, format=Path(args.figure).suffix[1:].lower())
        write_atomic(Path(args.figure), figure.getvalue())
        print(f"figure: {args.figure}")


def add_commands(subparsers) -> None:
    """Add ``compare`` to an argparse subparsers object."""
    cmd = subparsers.add_parser(
        "compare", help="how a simulated dataset differs from measured ones (realism report)",
        description="Per class and per window statistic (envelope line prominences, "
                    "kurtosis, crest factor, the kurtogram, the envelope's floor, the "
                    "spectrum's shape): the simulated and measured quantiles, the share of "
                    "measured windows inside the simulated p1-p99, and a classifier's AUC "
                    "between the two sides (docs/realism.md).")
    cmd.add_argument("simulated", metavar="SIM", help="the simulated dataset's folder")
    cmd.add_argument("measured", nargs="+", metavar="MEASURED",
                     help="measured datasets' folders (datagen import), each compared alone "
                          "and, with several, together")
    cmd.add_argument("--out", metavar="JSON", help="write the report as JSON (name it "
                     "realism.json in a run folder for diagnostics report to show it)")
    cmd.add_argument("--figure", metavar="PNG",
                     help="histograms of the key statistics, simulated against measured, "
                          "per class (or .pdf, .svg)")
    cmd.add_argument("--target-fs", dest="fs", type=_positive_number, default=12000.0,
                     metavar="HZ",
                     help="the windows' rate: every record is resampled to it (default 12000)")
    cmd.add_argument("--window-s", type=_positive_number, default=1.0, metavar="S",
                     help="window length, seconds; a record gives as many as it holds, none "
                          "overlapping (default 1)")
    cmd.add_argument("--snr", default="clean", metavar="LEVELS",
                     help="the simulated records' noise levels, comma-separated: clean and "
                          "SNRs in dB, every noise kind at each (default clean)")
    cmd.add_argument("--max-records", type=positive_int, default=None, metavar="N",
                     help="at most N simulated records of each class, drawn with --seed")
    cmd.add_argument("--split", choices=SPLITS, action="append", default=None,
                     help="the simulated records' split (repeatable; default every split)")
    cmd.add_argument("--channel", type=_assignment, action="append", default=[],
                     metavar="LOCATION=CHANNEL",
                     help="read records at this fault_location on this channel, replacing "
                          "the rule (repeatable; a channel alone: every record)")
    cmd.add_argument("--seed", type=seed_number, default=0,
                     help="the draw of --max-records and the classifier's folds (default 0)")
    cmd.add_argument("--workers", type=positive_int, default=None, metavar="N",
                     help="local worker processes for the statistics (default: every core)")
    cmd.add_argument("--all", action="store_true",
                     help="list every statistic in the table, not only the poorly covered "
                          "and the key ones")
    add_progress_argument(cmd)
    cmd.set_defaults(func=_compare)
