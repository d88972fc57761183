"""The ``import`` command: ``datagen import cwru PATH... --out DIR``.

``add_commands(subparsers)`` adds it to the main CLI (it sets ``func``); a bad
file ends in a :class:`~datagen.cwru.CwruError` (a DatasetError), which the CLI
reports in one line.
"""
from __future__ import annotations

import argparse

from .cwru import import_cwru
from .dataset import open_dataset, read_records

SOURCES = ("cwru",)


def _import(args: argparse.Namespace) -> None:
    out = import_cwru(args.paths, args.out, overwrite=args.overwrite)
    data = open_dataset(out)
    meta = read_records(out).set_index("run_id")
    for entry in data.manifest["config"]["files"]:
        row = meta.loc[f"cwru-{entry['number']}"]
        note = " (nominal rpm: the file stores none)" if entry["rpm_source"] == "nominal" else ""
        own = f"X{entry['number']:03d}"
        if entry["variables"] != own:
            note += f" (holds {entry['variables']}_* instead of {own}_*)"
        print(f"{entry['number']:>5} {row['fault_type']:<15} {row['fault_location']:<9} "
              f"fs {row['fs']:g} Hz, {60 * row['hp_speed_hz']:g} rpm, "
              f"BPFI {row['bpfi_hz']:.2f} Hz{note}")
    dropped = data.manifest["config"]["dropped_channels"]
    if dropped:
        print("dropped " + ", ".join(dropped) + ": not in every file")
    counts = data.manifest["counts"]
    print(f"{out}: {counts['records']} records, channels " + ", ".join(data.channels))


def add_commands(subparsers) -> None:
    """Add ``import`` to an argparse subparsers object."""
    cmd = subparsers.add_parser(
        "import", help="write measured data (CWRU .mat files) as a dataset",
        description="Read original CWRU Bearing Data Center .mat files (e.g. 105.mat) and "
                    "write them in the dataset layout: one test record per file, in m/s^2.")
    cmd.add_argument("source", choices=SOURCES, help="the data's origin")
    cmd.add_argument("paths", nargs="+", metavar="PATH", help=".mat files")
    cmd.add_argument("--out", required=True, metavar="DIR", help="output directory")
    cmd.add_argument("--overwrite", action="store_true", help="replace the dataset in DIR")
    cmd.set_defaults(func=_import)
