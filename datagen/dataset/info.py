"""``info``: a text summary of a dataset."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .reader import open_dataset
from .verify import count_problems
from .schema import NOISE_AT_READ, UNIT


def _value_counts(values: pd.Series, bin_width: float | None = None, unit: str = "") -> list[str]:
    """``value: count`` lines; numbers binned by ``bin_width`` when there are many."""
    binned = bin_width is not None and values.nunique() > 12
    if binned:
        values = np.floor(values / bin_width) * bin_width
    counts = values.value_counts().sort_index()
    if binned:
        return [f"  [{k:g}, {k + bin_width:g}){unit}: {v}" for k, v in counts.items()]
    return [f"  {k:g}{unit}: {v}" if unit else f"  {k}: {v}" for k, v in counts.items()]


# A section of more values than this is summarized, unless every value is asked for.
MAX_LISTED = 12


def _section(title: str, lines: list[str], everything: bool,
             summary: list[str] | None = None) -> list[str]:
    """A section's title and its ``value: count`` lines; past MAX_LISTED of them (and
    unless ``everything``), its ``summary``, or its first MAX_LISTED lines and a count."""
    if everything or len(lines) <= MAX_LISTED:
        return [f"{title}:", *lines]
    if summary is None:
        summary = [*lines[:MAX_LISTED], f"  ... and {len(lines) - MAX_LISTED} more"]
    return [f"{title}: {len(lines)} values (datagen info --all lists each):", *summary]


def _span(values: pd.Series) -> str:
    """``a`` where every value is a, else ``a-b``."""
    low, high = values.min(), values.max()
    return f"{low:.3g}" if low == high else f"{low:.3g}-{high:.3g}"


def _severity_summary(faulted: pd.DataFrame) -> list[str]:
    """Per fault class: its records, how many sizes and their ranges (mm)."""
    lines = []
    for kind, group in faulted.groupby("fault_type"):
        sizes = len(group[["fault_width_mm", "fault_depth_mm"]].drop_duplicates())
        lines.append(f"  {kind}: {len(group)} records of {sizes} sizes, width "
                     f"{_span(group['fault_width_mm'])} mm, depth "
                     f"{_span(group['fault_depth_mm'])} mm")
    return lines


def describe(root: str | Path, everything: bool = False) -> str:
    """A text summary: counts per class, location, severity, speed, SNR and split,
    size on disk and the schema, and a note wherever the manifest and its shards
    disagree (shards listed twice or not at all, their rows or channels, the counts).
    A section of more than MAX_LISTED values is summarized (the severities: per class,
    their count and ranges) unless ``everything``."""
    data = open_dataset(root)
    meta = data.read(columns=["run_id", "split", "fault_type", "fault_location", "fault_width_mm",
                              "fault_depth_mm", "hp_speed_hz", "snr_db", "noise_kind"])
    problems = data.shard_problems()
    problems += [p for p in count_problems(data.manifest, meta) if p not in problems]
    size = sum(p.stat().st_size for p in data.root.rglob("*") if p.is_file())
    faulted = meta[meta["fault_type"] != "normal"]
    severity = (faulted["fault_type"] + " " + faulted["fault_width_mm"].map("{:g}".format) + " x "
                + faulted["fault_depth_mm"].map("{:g}".format) + " mm")
    snr = pd.Series(["clean" if kind == "none" else f"{kind} {value:+g} dB"
                     for kind, value in zip(meta["noise_kind"], meta["snr_db"])], dtype=object)
    lines = [f"dataset {data.root} (schema {data.manifest['schema_version']}, "
             f"{data.manifest['source']}, rotorbench {data.manifest['package_version']}, "
             f"seed {data.manifest['seed']})",
             f"{meta['run_id'].nunique()} runs, {len(meta)} records, "
             f"{len(set(data.shard_paths))} shards, "
             f"{size / 1e6:.1f} MB on disk, layout {data.layout}"
             + (" (noisy records drawn when read)" if data.layout == NOISE_AT_READ else ""),
             *_section("records per split", _value_counts(meta["split"]), everything),
             *_section("records per class", _value_counts(meta["fault_type"]), everything),
             *_section("records per location", _value_counts(meta["fault_location"]),
                       everything),
             *_section("faulted records per severity (width x depth)",
                       _value_counts(severity), everything, _severity_summary(faulted)),
             *_section("records per HP speed", _value_counts(meta["hp_speed_hz"], 10.0, " Hz"),
                       everything),
             *_section("records per noise level", _value_counts(snr), everything),
             *_section("runs per split", _value_counts(meta.drop_duplicates("run_id")["split"]),
                       everything),
             "schema:", *(f"  {f.name}: {f.type}"
                          + (f" [{UNIT}]" if f.name in data.channels else "")
                          for f in data.schema)]
    lines += redraw_lines(data.manifest)
    lines += [f"note: {problem}; run datagen verify" for problem in problems]
    return "\n".join(lines)


def redraw_lines(manifest: dict, most: int = 3) -> list[str]:
    """What a generation drew again (its manifest's ``runs_redrawn``): a count and the
    first ``most`` runs with why; nothing where no run was drawn again."""
    redrawn = manifest.get("runs_redrawn") or {}
    runs = redrawn.get("runs") or {}
    if not runs:
        return []
    shown = [f"  run {index}: {'; '.join(reasons)}" for index, reasons in list(runs.items())[:most]]
    more = [f"  ... and {len(runs) - most} more (runs.parquet: run_redraws, run_rejected)"] \
        if len(runs) > most else []
    return [f"runs drawn again: {len(runs)} ({redrawn.get('count', 0)} draws rejected, "
            "each without a static equilibrium or diverging):", *shown, *more]
