"""The windows the realism report compares, and their statistics: each record's
channel nearest its bearing of interest (the bearing at its ``fault_location``,
whose lines its bpfi_hz ... ftf_hz columns give), resampled to one rate and cut into
non-overlapping windows, each with that bearing's lines at its own speed.

The channel rule (:data:`CHANNEL_RULE`, by the record's ``fault_location``): a
simulated record is read on the seat of its bearing (``support_right`` and
``intermediate_right``: ``acc_bR1_y``; the left ones: ``acc_bL1_y``), a measured one
on the housing of its faulted (or first) bearing (``drive_end``: ``acc_DE``,
``fan_end``: ``acc_FE``, ``non_drive_end``: ``acc_NDE``). Where the dataset does not
store that channel, the first channel of the rule it does store is read, else its
first channel. Entries given by the caller (``{location: channel}``, ``"*"`` for
every location) replace the rule's and must be stored.

Records are read through the records layer (:meth:`DatasetInfo.batches`), so that
the noisy records of a ``noise_at_read`` dataset are drawn, and their statistics
are computed in worker processes (:func:`datagen.generation.executors.run_jobs`).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Iterator, Sequence

import numpy as np
import pandas as pd

from ..dataset import DatasetError, DatasetInfo, FAULT_TYPES, machine_of, record_signals
from ..dsp import MIN_SIGNAL_SAMPLES, SignalError, resample, resampled_length
from ..generation.executors import run_jobs
from ..physics.bearings import machine_position
from ..progress import progress_bar
from ..validation import ConfigError
from .statistics import BASES, window_statistics

CHANNEL_RULE: dict[str, str] = {
    "support_right": "acc_bR1_y", "intermediate_right": "acc_bR1_y",
    "support_left": "acc_bL1_y", "intermediate_left": "acc_bL1_y",
    "drive_end": "acc_DE", "fan_end": "acc_FE", "non_drive_end": "acc_NDE",
}
EVERY_LOCATION = "*"
TACHO = "tacho_hz"
# The record columns the report reads besides the signals.
META_COLUMNS = ("record_id", "run_id", "split", "fault_type", "fault_location", "fs",
                "n_samples", "hp_speed_hz", "machine_bearings", "bpfi_hz", "bpfo_hz",
                "bsf_hz", "ftf_hz", "snr_db", "noise_kind")
WINDOWS_PER_JOB = 32        # about how many windows one job computes
CLEAN = "clean"


@dataclass(frozen=True)
class Windowing:
    """How records become windows: resampled to ``fs_hz``, cut into windows of
    ``window_s`` seconds, none overlapping."""

    fs_hz: float = 12000.0
    window_s: float = 1.0

    def __post_init__(self):
        if not (isinstance(self.fs_hz, (int, float)) and math.isfinite(self.fs_hz)
                and self.fs_hz > 0):
            raise ConfigError(f"fs = {self.fs_hz!r}: expected a positive rate in Hz")
        if not (isinstance(self.window_s, (int, float)) and math.isfinite(self.window_s)
                and self.window_s > 0):
            raise ConfigError(f"window_s = {self.window_s!r}: expected a positive number "
                              "of seconds")
        if self.length < MIN_SIGNAL_SAMPLES:
            raise ConfigError(f"window_s = {self.window_s:g}: {self.length} samples at "
                              f"{self.fs_hz:g} Hz; the kurtogram needs at least "
                              f"{MIN_SIGNAL_SAMPLES}")

    @property
    def length(self) -> int:
        """Samples in a window (int)."""
        return int(round(self.window_s * self.fs_hz))


def channel_rule(overrides: dict[str, str] | None = None) -> dict[str, str]:
    """CHANNEL_RULE with the caller's entries ({location or "*": channel}) on top."""
    rule = dict(CHANNEL_RULE)
    for location, channel in (overrides or {}).items():
        if not (isinstance(channel, str) and channel.startswith("acc_")):
            raise ConfigError(f"channel for {location!r} = {channel!r}: expected a channel "
                              "name (acc_...)")
        rule[location] = channel
    return rule


def record_channel(location: str, available: Sequence[str], overrides: dict[str, str]
                   ) -> str:
    """The channel a record at ``location`` is read on (the module's rule)."""
    given = overrides.get(EVERY_LOCATION, overrides.get(location))
    if given is not None:
        if given not in available:
            raise ConfigError(f"channel {given!r} (for {location}): not stored; the dataset "
                              "has " + ", ".join(available))
        return given
    rule = channel_rule(overrides)
    if rule.get(location) in available:
        return rule[location]
    return next((c for c in rule.values() if c in available), available[0])


def read_records(data: DatasetInfo, split: str | Sequence[str] | None = None) -> pd.DataFrame:
    """The records' META_COLUMNS, of a class of FAULT_TYPES, and each record's
    ``shaft_hz``: its bearing of interest's inner-ring speed (Hz)."""
    missing = [c for c in META_COLUMNS if c not in data.schema.names]
    if missing:
        raise DatasetError(f"{data.root}: no column " + ", ".join(missing)
                           + " (the realism report reads each record's bearing lines)")
    meta = data.read(columns=list(META_COLUMNS), split=split)
    meta = meta[meta["fault_type"].isin(FAULT_TYPES)].reset_index(drop=True)
    shafts = []
    for record_id, bearings, location, speed in zip(meta["record_id"], meta["machine_bearings"],
                                                    meta["fault_location"], meta["hp_speed_hz"]):
        try:
            shafts.append(machine_position(machine_of(bearings), location).inner_ring_hz(speed))
        except KeyError as err:
            raise DatasetError(f"{data.root}: record {record_id!r}: {err.args[0]}") from None
    meta["shaft_hz"] = np.asarray(shafts, dtype=float)
    return meta.drop(columns=["machine_bearings"])


def parse_snr(levels: Sequence) -> tuple:
    """Noise levels as given (``"clean"`` or a number of dB, or a comma-separated
    string of them) -> a tuple of "clean" and floats."""
    items = levels.split(",") if isinstance(levels, str) else list(levels)
    out = []
    for item in items:
        text = str(item).strip()
        if text == CLEAN:
            out.append(CLEAN)
            continue
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise ConfigError(f"snr {text[:40]!r}: expected {CLEAN!r} or a number of dB")
        out.append(value)
    if not out:
        raise ConfigError("snr: expected at least one level (clean, or a number of dB)")
    return tuple(dict.fromkeys(out))


def select_records(meta: pd.DataFrame, snr: Sequence = (CLEAN,), max_records: int | None = None,
                   seed: int = 0) -> pd.DataFrame:
    """The records at the noise levels ``snr`` (parse_snr's; a number keeps every noise
    kind at that SNR) and at most ``max_records`` of each class, drawn with ``seed``."""
    levels = parse_snr(snr)
    clean = meta["noise_kind"] == "none"
    keep = np.zeros(len(meta), dtype=bool)
    for level in levels:
        keep |= clean if level == CLEAN else (~clean & np.isclose(meta["snr_db"], level))
    chosen = meta[keep].sort_values("record_id").reset_index(drop=True)
    if max_records is None:
        return chosen
    if isinstance(max_records, bool) or not isinstance(max_records, int) or max_records < 1:
        raise ConfigError(f"max_records = {max_records!r}: expected an integer >= 1")
    rng = np.random.default_rng(seed)
    picked = [rng.choice(rows, size=min(max_records, len(rows)), replace=False)
              for _, rows in sorted(chosen.groupby("fault_type").indices.items())]
    return chosen.iloc[np.sort(np.concatenate(picked))].reset_index(drop=True) \
        if picked else chosen


def _jobs(records: pd.DataFrame, windowing: Windowing) -> Iterator[pd.DataFrame]:
    """The records in chunks of about WINDOWS_PER_JOB windows (a record a chunk at least)."""
    start, windows = 0, 0
    for end, count in enumerate(records["n_windows"], start=1):
        windows += count
        if windows >= WINDOWS_PER_JOB:
            yield records.iloc[start:end]
            start, windows = end, 0
    if start < len(records):
        yield records.iloc[start:]


def _record_windows(x: np.ndarray, fs: float, tacho: np.ndarray | None, windowing: Windowing
                    ) -> tuple[np.ndarray, np.ndarray]:
    """A record's windows (k, length) at the windows' rate, and each window's speed
    over the record's mean (k,), 1 without a tachometer."""
    y = resample(np.asarray(x, dtype=np.float64), fs, windowing.fs_hz)
    k = len(y) // windowing.length
    windows = y[:k * windowing.length].reshape(k, windowing.length)
    if tacho is None:
        return windows, np.ones(k)
    # The tachometer's mean under each window, at the record's rate.
    edges = np.minimum(np.rint(np.arange(k + 1) * windowing.window_s * fs).astype(np.int64),
                       len(tacho))
    sums = np.concatenate([[0.0], np.cumsum(tacho, dtype=np.float64)])
    means = (sums[edges[1:]] - sums[edges[:-1]]) / np.maximum(np.diff(edges), 1)
    return windows, means / tacho.mean()


def _window_job(shared: tuple[DatasetInfo, Windowing], records: pd.DataFrame) -> pd.DataFrame:
    """The statistics of the windows of some records (run_jobs' job)."""
    data, windowing = shared
    channels = list(dict.fromkeys(records["channel"]))
    tacho = [TACHO] if TACHO in data.schema.names else []
    by_id = records.set_index("record_id")
    stacks, bases, nyquists, rows = [], [], [], []
    for batch in data.batches(columns=["record_id", *tacho, *channels],
                              filters={"record_id": list(records["record_id"])}):
        ids = batch.column("record_id").to_pylist()
        traces = batch.column(TACHO) if tacho else None
        for i, (record_id, signal) in enumerate(zip(ids, record_signals(batch, channels))):
            row = by_id.loc[record_id]
            trace = (traces[i].values.to_numpy(zero_copy_only=False)
                     if traces is not None and traces[i].is_valid else None)
            try:
                windows, speed = _record_windows(signal[channels.index(row["channel"])],
                                                 float(row["fs"]), trace, windowing)
            except SignalError as err:
                raise DatasetError(f"{data.root}: record {record_id!r}: {err}") from None
            stacks.append(windows)
            bases.append(speed[:, None] * row[[f"{b}_hz" for b in BASES]].to_numpy(float))
            nyquists.append(np.full(len(windows), min(float(row["fs"]), windowing.fs_hz) / 2))
            rows += [(record_id, k) for k in range(len(windows))]
    stats = window_statistics(np.concatenate(stacks), windowing.fs_hz, np.concatenate(bases),
                              np.concatenate(nyquists))
    index = pd.DataFrame(rows, columns=["record_id", "window"])
    keys = records[["record_id", "run_id", "fault_type", "channel"]]
    return pd.concat([index.merge(keys, on="record_id", how="left"), stats], axis=1)


def plan_windows(data: DatasetInfo, records: pd.DataFrame, windowing: Windowing,
                 channels: dict[str, str] | None = None) -> pd.DataFrame:
    """The records that hold a window, each with the channel it is read on
    (``channel``, the module's rule with ``channels`` on top: {location or "*":
    channel}) and its number of windows (``n_windows``); checked before any is read."""
    records = records.copy()
    records["channel"] = [record_channel(loc, data.channels, channels or {})
                          for loc in records["fault_location"]]
    records["n_windows"] = [resampled_length(int(n), float(fs), windowing.fs_hz)
                            // windowing.length
                            for n, fs in zip(records["n_samples"], records["fs"])]
    records = records[records["n_windows"] > 0].reset_index(drop=True)
    if records.empty:
        raise DatasetError(f"{data.root}: no record holds a window of {windowing.window_s:g} s")
    return records


def dataset_windows(data: DatasetInfo, records: pd.DataFrame, windowing: Windowing,
                    workers: int | None = None, progress: bool = False) -> pd.DataFrame:
    """The statistics of every window of the given records of a dataset.

    Parameters
    ----------
    data : DatasetInfo
        The opened dataset.
    records : pandas.DataFrame
        Some of its records, as :func:`plan_windows` gives them.
    windowing : Windowing
        The windows' rate and length.
    workers : int, optional
        Local worker processes (default every core; 1: here).
    progress : bool
        Draw a progress bar over the records.

    Returns
    -------
    pandas.DataFrame
        One row per window: record_id, window (its index in the record), run_id,
        fault_type, channel, then the statistics (datagen.realism.statistics).
    """
    parts = []
    with progress_bar(total=len(records), show=progress, unit="record",
                      desc=f"statistics of {data.root.name}") as bar:
        for part in run_jobs(_window_job, _jobs(records, windowing), shared=(data, windowing),
                             workers=workers, ordered=True, preload=(__name__,)):
            parts.append(part)
            bar.update(part["record_id"].nunique())
    return pd.concat(parts, ignore_index=True)
