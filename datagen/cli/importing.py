"""The ``import`` command: measured recordings into a dataset.

    datagen import table LABELS --out DIR    a label table (CSV or TOML), any format
    datagen import cwru PATH... --out DIR    CWRU .mat files, by the built-in table

``add_commands(subparsers)`` adds it to the main CLI (it sets ``func``). A malformed
table raises a TableError (a ConfigError: exit 2), a recording that cannot be
imported a RecordingError (a DatasetError: exit 1); either is one line naming the
row, and nothing is written.
"""
from __future__ import annotations

import argparse
import sys

from ..importing.cwru import import_cwru
from ..dataset import open_dataset, read_records
from ..importing import MAX_SAMPLES, NYQUIST_POLICIES, import_table
from .runner import add_progress_argument, wants_progress


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number >= 1")
    return value


def _options(args: argparse.Namespace) -> dict:
    return {"overwrite": args.overwrite, "max_samples": args.max_samples,
            "nyquist": args.nyquist, "progress": wants_progress(args)}


def _span(values, digits: str = "g") -> str:
    """``a`` where every value is a, else ``a-b``, the range of the records'."""
    low, high = values.min(), values.max()
    return f"{low:{digits}}" if low == high else f"{low:{digits}}-{high:{digits}}"


def _speed(entry: dict, speeds) -> str:
    varies = " (record means, per sample)" if entry["speed_varies"] else ""
    return f"{_span(60 * speeds)} rpm ({_span(speeds, '.4g')} Hz){varies}"


def _lines(rows) -> str:
    """The faulted bearing's lines at each record's speed, Hz."""
    return ", ".join(f"{name.upper()} {_span(rows[f'{name}_hz'], '.2f')}"
                     for name in ("bpfi", "bpfo", "bsf", "ftf")) + " Hz"


def print_summary(out) -> None:
    """One line per recording (labels, rate, speed in rpm and Hz, the faulted
    bearing's BPFI, BPFO, BSF and FTF, records, notes), the channels dropped, and the
    dataset's totals; the warnings (the manifest's, one line each) on stderr."""
    data = open_dataset(out)
    config = data.manifest["config"]
    meta = read_records(out)
    for entry in config["recordings"]:
        rows = meta[meta["run_id"] == entry["recording_id"]]
        first = rows.iloc[0]
        notes = "".join(f" ({note})" for note in [*entry.get("notes", []),
                                                   *filter(None, [entry.get("note")])])
        print(f"{entry['recording_id']:<10} {first['fault_type']:<15} {first['fault_location']:<9} "
              f"fs {first['fs']:g} Hz, {_speed(entry, rows['hp_speed_hz'])}, "
              f"{_lines(rows)}, {len(rows)} record(s){notes}")
    for warning in config["warnings"]:
        print(f"warning: {warning}", file=sys.stderr)
    if config["dropped_channels"]:
        print("dropped " + ", ".join(config["dropped_channels"]) + ": not in every recording")
    counts = data.manifest["counts"]
    print(f"{out}: {counts['records']} records, channels " + ", ".join(data.channels))


def _import_table(args: argparse.Namespace) -> None:
    print_summary(import_table(args.labels, args.out, root=args.root, **_options(args)))


def _import_cwru(args: argparse.Namespace) -> None:
    print_summary(import_cwru(args.paths, args.out, **_options(args)))


def _common(cmd: argparse.ArgumentParser) -> None:
    cmd.add_argument("--out", required=True, metavar="DIR", help="output directory")
    cmd.add_argument("--overwrite", action="store_true", help="replace the dataset in DIR")
    cmd.add_argument("--max-samples", type=_positive_int, default=MAX_SAMPLES, metavar="N",
                     help="refuse a recording whose variables declare more samples than "
                          f"this together, before they are read (default {MAX_SAMPLES})")
    cmd.add_argument("--nyquist", choices=NYQUIST_POLICIES, default="refuse",
                     help="a recording whose faulted bearing's lines up to 3 x BPFI do not "
                          "lie below fs/2: refuse it (default) or import it with a warning")
    add_progress_argument(cmd)


def add_commands(subparsers) -> None:
    """Add ``import table`` and ``import cwru`` to an argparse subparsers object."""
    cmd = subparsers.add_parser(
        "import", help="write measured recordings as a dataset",
        description="Read measured recordings and write them in the dataset layout, in "
                    "m/s^2, labelled: any format from a label table, or CWRU files.")
    sources = cmd.add_subparsers(dest="source", required=True, metavar="{table,cwru}")
    table = sources.add_parser(
        "table", help="the recordings of a label table (CSV or TOML)",
        description="One row per recording: its file and variables, rate, unit, speed, "
                    "the machine's bearings and the labels (docs/measured-data.md).")
    table.add_argument("labels", metavar="LABELS", help="the label table (.csv or .toml)")
    table.add_argument("--root", metavar="DIR",
                       help="the folder the table's files are relative to (default: the "
                            "table's folder)")
    _common(table)
    table.set_defaults(func=_import_table)
    cwru = sources.add_parser(
        "cwru", help="original CWRU Bearing Data Center .mat files",
        description="Read original CWRU .mat files (e.g. 105.mat), labelled by the "
                    "built-in table configs/labels/cwru.toml: one test record per file.")
    cwru.add_argument("paths", nargs="+", metavar="PATH", help=".mat files")
    _common(cwru)
    cwru.set_defaults(func=_import_cwru)
