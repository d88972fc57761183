"""The dataset commands: ``generate``, ``info`` and ``verify``.

``add_commands(subparsers)`` adds them to the main CLI (:mod:`datagen.cli`), each
setting ``func``; the main CLI turns their errors into one line on stderr.
"""
from __future__ import annotations

import argparse
import io
from pathlib import Path
import sys

from .runner import (add_execution_arguments, add_progress_argument, check_figure,
                     positive_int, seed_number, wants_progress)
from ..dataset import (LAYOUTS, PREVIOUS, SPLITS, DatasetError, describe, is_empty_dir,
                       redraw_lines, verify, write_atomic)
from ..dataset.info import MAX_LISTED
from ..generation.generator import generate
from ..generation.sweep import MAX_RUNS


def _generate(args: argparse.Namespace) -> None:
    if args.resume and is_empty_dir(Path(args.out)):
        print(f"{args.out}: nothing to resume (no such folder, or an empty one); starting a new "
              "generation", file=sys.stderr)
    try:
        manifest = generate(args.config, args.out, workers=args.workers,
                            scheduler=args.scheduler, resume=args.resume,
                            overwrite=args.overwrite, seed=args.seed,
                            progress=wants_progress(args),
                            connect_timeout_s=args.connect_timeout, max_runs=args.max_runs,
                            layout=args.layout)
    except BaseException:
        kept = Path(args.out) / PREVIOUS
        if kept.is_dir():
            print(f"note: {kept} keeps the dataset being replaced (--resume completes the "
                  "new one and then removes it)", file=sys.stderr)
        raise
    counts = manifest["counts"]
    size = sum(s["bytes"] for s in manifest["shards"]) / 1e6
    print(f"{args.out}: {_count(counts['runs'], 'run')}, {_count(counts['records'], 'record')} "
          f"in {_count(counts['shards'], 'shard')} ({size:.1f} MB)")
    for line in redraw_lines(manifest):
        print(line)
    empty = [split for split in SPLITS if not counts["split"].get(split)]
    if empty:
        print(f"note: no record in split {', '.join(empty)}: methods train on train and fit "
              "on val (more runs, or the [split] fractions, fill them)", file=sys.stderr)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _info(args: argparse.Namespace) -> None:
    if args.figure:                 # before the coverage is spent on it
        check_figure("--figure", args.figure)
    print(describe(args.dir, everything=args.all))
    if args.coverage or args.figure:
        from ..dataset.coverage import coverage, describe_coverage, plot_coverage
        cov = coverage(args.dir, max_healthy=args.max_healthy)
        print(describe_coverage(cov))
        if args.figure:
            figure = io.BytesIO()
            plot_coverage(cov, figure, format=Path(args.figure).suffix[1:].lower())
            write_atomic(Path(args.figure), figure.getvalue())
            print(f"coverage figure: {args.figure}")


def _verify(args: argparse.Namespace) -> None:
    problems = verify(args.dir)
    for line in problems:
        print(line)
    if problems:
        more = f" (and {len(problems) - 1} more, listed above)" if len(problems) > 1 else ""
        raise DatasetError(f"{args.dir}: verification failed: {problems[0]}{more}")
    print(f"{args.dir}: ok (checksums, row counts, schema, splits and values)")


def add_commands(subparsers) -> None:
    """Add generate, info and verify to an argparse subparsers object."""
    gen = subparsers.add_parser(
        "generate", help="run a sweep into a Parquet dataset",
        description="Simulate every run of a sweep config and write the dataset "
                    "(manifest.json, runs.parquet, records/part-NNNNN.parquet).")
    gen.add_argument("config", nargs="?", default=None,
                     help="sweep TOML (default: the packaged quick.toml; with --resume, "
                          "the config stored in DIR)")
    gen.add_argument("--out", required=True, metavar="DIR", help="output directory")
    add_execution_arguments(gen)
    mode = gen.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true",
                      help="complete an interrupted generation in DIR")
    mode.add_argument("--overwrite", action="store_true", help="replace the dataset in DIR")
    gen.add_argument("--seed", type=seed_number, default=None, help="replace the config's seed")
    add_progress_argument(gen)
    gen.add_argument("--max-runs", type=positive_int, default=MAX_RUNS, metavar="N",
                     help=f"refuse a sweep of more runs (default {MAX_RUNS})")
    gen.add_argument("--layout", choices=LAYOUTS, default=None,
                     help="replace the config's output.layout: noise_at_read stores each run's "
                          "clean record once and draws the noisy ones again when read (the "
                          "same samples, a fraction of the disk)")
    gen.set_defaults(func=_generate)

    info = subparsers.add_parser("info", help="counts, size and schema of a dataset")
    info.add_argument("dir", metavar="DIR")
    info.add_argument("--all", action="store_true",
                      help="list every value of each section (by default a section of more "
                           f"than {MAX_LISTED} values is summarized: the severities per class, "
                           "with their ranges)")
    info.add_argument("--coverage", action="store_true",
                      help="also what the dataset covers: machines per split, the distribution "
                           "of every drawn parameter, healthy source and sensor, and the "
                           "healthy records' strongest shaft-order envelope line")
    info.add_argument("--figure", metavar="PNG", default=None,
                      help="with the coverage, a histogram of each distribution, the faulted "
                           "runs' widths and depths per class among them (implies --coverage)")
    info.add_argument("--max-healthy", type=positive_int, default=200, metavar="N",
                      help="healthy clean records read for the envelope line (default 200)")
    info.set_defaults(func=_info)

    ver = subparsers.add_parser("verify", help="check a dataset's checksums, row counts, schema and values")
    ver.add_argument("dir", metavar="DIR")
    ver.set_defaults(func=_verify)
