"""Command line: ``datagen simulate | generate | info | verify | import | compare``.

Every expected failure (a bad config, a missing file, a diverging run, a corrupt
dataset) ends in one line on stderr and a non-zero exit: 2 for a bad config or
bad arguments, 1 for the rest.
"""
from __future__ import annotations

import argparse
import hashlib
import io
import json
from pathlib import Path

from . import dataset as cli_dataset, importing as cli_import, realism as cli_realism
from ..physics.bearings import machine_position
from .runner import Parser, check_figure, check_writable, run_command
from ..config import ConfigError, default_config_path, load_config, parse_assignment
from ..dataset import (DatasetError, encode_shard, records_table, simulated_record,
                       write_all_atomic)
from ..physics.equilibrium import EquilibriumError
from ..physics.model import CHANNELS
from ..physics.simulation import SimulationDiverged, simulate


def _overrides(assignments: list[str]) -> dict:
    return dict(parse_assignment(a) for a in assignments)


def _print_frequencies(meta: dict) -> None:
    faulted = machine_position(meta["machine_bearings"], meta["fault_location"])
    print(f"{meta['fault_type']} fault on {meta['fault_location']} ({meta['bearing_model']}), "
          f"HP {meta['hp_speed_hz']:g} Hz, LP {meta['lp_speed_hz']:g} Hz; "
          f"orders of the inner ring's {faulted.inner_ring_hz(meta['hp_speed_hz']):g} Hz:")
    for name in ("bpfi", "bpfo", "bsf", "ftf", "fvc"):
        print(f"  {name.upper():5s} {meta[name + '_hz']:9.3f} Hz  {meta[name + '_order']:8.4f} x")


def _check_outputs(args: argparse.Namespace) -> None:
    """The output paths and the plotted channel, before a simulation is spent on them."""
    check_writable("--out", Path(args.out), "record (e.g. run.parquet)")
    if args.plot:
        check_figure("--plot", args.plot, args.out)
        if args.channel not in CHANNELS:
            raise ConfigError(f"--channel {args.channel!r}: expected one of " + ", ".join(CHANNELS))


def cmd_simulate(args: argparse.Namespace) -> None:
    config = args.config or default_config_path()
    cfg = load_config(config, _overrides(args.set))
    _check_outputs(args)
    result = simulate(cfg)
    meta = result.metadata
    _print_frequencies(meta)
    run_id = hashlib.sha256(json.dumps(cfg.to_tree(), sort_keys=True).encode()).hexdigest()[:16]
    record = simulated_record(meta, result.channels, record_id=f"{run_id}-clean",
                              run_id=run_id, split="test")
    table = records_table([record], list(result.channels))
    out = Path(args.out)
    files = {out: encode_shard(table)}
    if args.plot:
        from .plot import plot_channel
        figure = io.BytesIO()
        plot_channel(result.channels[args.channel], meta["fs"], meta, figure,
                     channel=args.channel, format=Path(args.plot).suffix[1:].lower())
        files[Path(args.plot)] = figure.getvalue()
    write_all_atomic(files)         # both or neither
    print(f"wrote {out} (1 record, {len(result.t)} samples at {meta['fs']:g} Hz, "
          f"{len(result.channels)} channels)")
    if args.plot:
        print(f"wrote {args.plot}")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="datagen", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="run one scenario and write one record")
    sim.add_argument("--config", help="scenario TOML, read on top of the paper defaults "
                                      "(default: the packaged paper config)")
    sim.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                     help="override one key (repeatable)")
    sim.add_argument("--out", required=True, help="output Parquet file (one record)")
    sim.add_argument("--plot", help="PNG (or PDF, SVG): waveform, spectrum and envelope spectrum")
    sim.add_argument("--channel", default="acc_bR1_y",
                     help="channel to plot (default acc_bR1_y)")
    sim.set_defaults(func=cmd_simulate)
    cli_dataset.add_commands(sub)
    cli_import.add_commands(sub)
    cli_realism.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run_command("datagen", build_parser(), argv, (ConfigError,),
                       (SimulationDiverged, EquilibriumError, DatasetError))

