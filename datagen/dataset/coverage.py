"""What a generated dataset covers, at a glance (``datagen info DIR --coverage``): the
machines and their splits, the distribution of every parameter drawn per machine or
per run (runs.parquet), of each healthy source's level and of what each channel's
sensor drew, and what the healthy records show in their envelope spectrum: the
strongest line at a shaft order above the spectrum's floor."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import re

import numpy as np
import pandas as pd

from ..dsp import SignalError, envelope_spectrum
from .reader import open_dataset
from .schema import machine_of

# What the healthy records' envelope spectra are read in: a band the resonances of the
# machines' structure and mounts fill, at most, and how many shaft orders are looked at.
ENVELOPE_BAND_HZ = (1000.0, 10000.0)
SHAFT_ORDERS = 10
QUANTILES = (0.0, 0.1, 0.5, 0.9, 1.0)
# The run columns whose distribution is shown besides the drawn keys (what the workers
# added and what the chains drew: chain_<channel>_<parameter>, grouped over channels).
ADDED_PREFIXES = ("fault_contribution_db", "interference_distractor_order")


@dataclass
class Coverage:
    """numbers: column -> its values over the runs (numeric); choices: column -> counts
    of each value (text or few values); machines: count per split; envelope_db: the
    strongest shaft-order line over the floor of each healthy record looked at (dB);
    sizes_mm: fault class -> (n, 2) width and depth of each of its faulted runs."""

    machines: dict[str, int]
    numbers: dict[str, np.ndarray] = field(default_factory=dict)
    choices: dict[str, dict] = field(default_factory=dict)
    envelope_db: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sizes_mm: dict[str, np.ndarray] = field(default_factory=dict)


_RANDOM_KINDS = ("uniform", "loguniform", "normal", "choice", "integer")


def _random_keys(table: dict, prefix: str = "") -> list[str]:
    """The dotted keys of a sweep's random table (nested tables or dotted keys), down
    to each random spec (a table naming one of _RANDOM_KINDS)."""
    keys = []
    for key, value in table.items():
        if isinstance(value, dict) and not any(kind in value for kind in _RANDOM_KINDS):
            keys += _random_keys(value, f"{prefix}{key}.")
        else:
            keys.append(f"{prefix}{key}")
    return keys


def _drawn_keys(config: dict) -> list[str]:
    """The scenario keys a sweep config draws: per machine, then per run."""
    sweep = config.get("sweep", {})
    tables = [(config.get("machines") or {}).get("random", {}), sweep.get("random", {}),
              *(group.get("random", {}) for group in sweep.get("group", []))]
    return list(dict.fromkeys(key for table in tables for key in _random_keys(table)))


_CHAIN = re.compile(r"^chain_acc_\w+?_(resonance\d+_hz|q\d+|amplification\d+|highpass_hz"
                    r"|gain_db|bits|clip_level)$")


def _chain_columns(runs: pd.DataFrame) -> dict[str, np.ndarray]:
    """chain_<channel>_<parameter> columns, one distribution per parameter over every
    channel (chain_resonance1_hz, chain_q1, chain_gain_db, ...)."""
    out: dict[str, list] = {}
    for column in runs.columns:
        match = _CHAIN.match(column)
        if match:
            values = pd.to_numeric(runs[column], errors="coerce").dropna().to_numpy()
            out.setdefault(f"chain_{match.group(1)}", []).append(values)
    return {name: np.concatenate(parts) for name, parts in out.items()}


def shaft_line_db(x: np.ndarray, fs: float, shaft_hz: float) -> float:
    """The strongest of the first SHAFT_ORDERS shaft-order lines of x's squared
    envelope spectrum (in ENVELOPE_BAND_HZ, capped at 0.45 fs) over the spectrum's
    median up to the last of them, in dB; NaN where the band does not fit."""
    band = (ENVELOPE_BAND_HZ[0], min(ENVELOPE_BAND_HZ[1], 0.45 * fs))
    try:
        freqs, amp = envelope_spectrum(x, fs, band)
    except SignalError:
        return float("nan")
    top = (SHAFT_ORDERS + 0.5) * shaft_hz
    floor = np.median(amp[(freqs > 0.5 * shaft_hz) & (freqs < top)])
    step = freqs[1]
    peaks = [amp[np.abs(freqs - k * shaft_hz) <= max(step, 0.01 * k * shaft_hz)].max()
             for k in range(1, SHAFT_ORDERS + 1) if k * shaft_hz < freqs[-1]]
    if not peaks or floor <= 0:
        return float("nan")
    return float(10 * np.log10(max(peaks) / floor))


def coverage(root: str | Path, max_healthy: int = 200, seed: int = 0) -> Coverage:
    """The coverage of a dataset; its healthy clean records' envelope statistic is
    read from at most max_healthy of them (a seeded sample), first channel."""
    data = open_dataset(root)
    runs = data.runs()
    config = (data.manifest or {}).get("config", {})
    per_split = runs.drop_duplicates("machine_id")["split"].value_counts()
    out = Coverage({split: int(n) for split, n in per_split.items()})
    columns = [k for k in _drawn_keys(config) if k in runs.columns]
    columns += [c for c in runs.columns if c.startswith(ADDED_PREFIXES)]
    for column in columns:
        values = runs[column]
        numeric = pd.to_numeric(values, errors="coerce")
        if numeric[values.notna()].notna().all() and values.nunique() > 6:
            out.numbers[column] = numeric.to_numpy(dtype=float)
        else:
            out.choices[column] = {str(k): int(v) for k, v in
                                   values.astype(str).value_counts().sort_index().items()}
    out.numbers.update(_chain_columns(runs))
    out.envelope_db = _healthy_envelopes(data, max_healthy, seed)
    out.sizes_mm = _fault_sizes(data)
    return out


def _fault_sizes(data) -> dict[str, np.ndarray]:
    """Fault class -> (n, 2) fault_width_mm and fault_depth_mm of its runs."""
    runs = data.read(columns=["run_id", "fault_type", "fault_width_mm", "fault_depth_mm"]
                     ).drop_duplicates("run_id")
    faulted = runs[runs["fault_type"] != "normal"]
    return {kind: group[["fault_width_mm", "fault_depth_mm"]].to_numpy(dtype=float)
            for kind, group in faulted.groupby("fault_type")}


def _healthy_envelopes(data, max_healthy: int, seed: int) -> np.ndarray:
    records = data.read(columns=["record_id", "fault_type", "noise_kind", "fs",
                                 "hp_speed_hz", "machine_bearings"])
    healthy = records[(records["fault_type"] == "normal") & (records["noise_kind"] == "none")]
    if healthy.empty:
        return np.zeros(0)
    chosen = healthy.sample(min(max_healthy, len(healthy)), random_state=seed)
    channel = data.channels[0]
    frame = data.read(columns=["record_id", channel],
                      filters={"record_id": list(chosen["record_id"])})
    signals = dict(zip(frame["record_id"], frame[channel]))
    values = []
    for _, row in chosen.iterrows():
        inner_hz = max(b.inner_ring_order for b in machine_of(row["machine_bearings"])) \
            * row["hp_speed_hz"]
        values.append(shaft_line_db(np.asarray(signals[row["record_id"]], dtype=float),
                                    row["fs"], inner_hz))
    return np.asarray(values)


def _quantiles(values: np.ndarray) -> str:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return "none finite"
    q = np.quantile(finite, QUANTILES)
    text = " / ".join(f"{v:.4g}" for v in q)
    rest = values.size - finite.size
    return text + (f"  ({rest} not finite)" if rest else "")


def describe_coverage(cov: Coverage) -> str:
    """Text lines: machines per split, then each distribution (min / p10 / median /
    p90 / max, or the count of each choice)."""
    lines = ["machines per split: " + ", ".join(f"{k} {v}" for k, v in sorted(cov.machines.items())),
             "drawn and recorded values (min / p10 / median / p90 / max):"]
    lines += [f"  {name}: {_quantiles(values)}" for name, values in cov.numbers.items()]
    lines += ["choices (count of each):"]
    lines += [f"  {name}: " + ", ".join(f"{k} {v}" for k, v in counts.items())
              for name, counts in cov.choices.items()]
    lines.append(f"healthy records, strongest shaft-order envelope line over the floor "
                 f"(dB, {cov.envelope_db.size} records): {_quantiles(cov.envelope_db)}")
    if cov.sizes_mm:
        lines.append("faulted runs per class, fault width; depth (mm, min / p10 / median / "
                     "p90 / max):")
        lines += [f"  {kind} ({len(sizes)} runs): {_quantiles(sizes[:, 0])}; "
                  f"{_quantiles(sizes[:, 1])}" for kind, sizes in cov.sizes_mm.items()]
    return "\n".join(lines)


def _size_bins(values: np.ndarray, bins: int = 30) -> np.ndarray | int:
    """Histogram bins: even on a log axis where the finite positive values span more
    than a decade, else ``bins`` even ones."""
    finite = values[np.isfinite(values)]
    if finite.size and finite.min() > 0 and finite.max() > 10 * finite.min():
        return np.geomspace(finite.min(), finite.max(), bins + 1)
    return bins


def plot_coverage(cov: Coverage, out, format: str = "png") -> None:
    """A figure of every distribution, a histogram per number and bars per choice,
    written to out (a path or a binary file) in format (png, pdf, svg)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(name, values) for name, values in cov.numbers.items()]
    panels += [(name, counts) for name, counts in cov.choices.items()]
    panels.append(("healthy: shaft-order envelope line over floor (dB)", cov.envelope_db))
    panels += [(f"faulted runs: fault {what} (mm), per class",
                {kind: sizes[:, column] for kind, sizes in cov.sizes_mm.items()})
               for column, what in enumerate(("width", "depth")) if cov.sizes_mm]
    cols = 4
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(16, 2.6 * rows), squeeze=False)
    for ax, (name, values) in zip(axes.flat, panels):
        if name.startswith("faulted runs"):
            every = np.concatenate(list(values.values()))
            bins = _size_bins(every)
            ax.hist([v[np.isfinite(v)] for v in values.values()], bins=bins, stacked=True,
                    label=list(values))
            if not isinstance(bins, int):
                ax.set_xscale("log")
            ax.legend(fontsize=6)
        elif isinstance(values, dict):
            ax.bar(range(len(values)), list(values.values()))
            ax.set_xticks(range(len(values)), list(values), rotation=60, fontsize=6)
        else:
            finite = np.asarray(values, dtype=float)
            finite = finite[np.isfinite(finite)]
            ax.hist(finite, bins=30)
        ax.set_title(name, fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out, dpi=90, format=format)
    plt.close(fig)
