"""Windows cut from the records of a dataset at read time.

One record (a simulation run at one noise level, or one measured recording) holds a
full-length signal per channel; windows are cut inside one record, so the windows
of one run never land in two splits. How they are cut is one :class:`WindowSpec`,
passed whole. :func:`load_windows` gives a split as ``(X, y, meta)``: X a
:class:`WindowArray` (read lazily, block by block, so that a split bigger than
memory can be scored or streamed), y the labels, meta one row per window (its
record's columns, ``record_index``, ``window_start``, ``record_fs`` and
``window_fs``: the rate of the record and of the window, in Hz). For torch,
:class:`WindowDataset` streams a WindowArray's windows, each with its rate, label
and record index (:mod:`diagnostics.models.torch_data`). Every dataset is read through
:mod:`datagen.dataset`; nothing here imports torch.
"""
from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, fields, replace
import math
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np
import pandas as pd

from datagen.dataset import (CHANNEL_PREFIX, CLASSES, FAULT_TYPES, DatasetError, DatasetInfo,
                             machine_of, open_dataset, record_signals, split_names)
from datagen.dsp import (SignalError, bandpass, order_rate, resample, resampled_length)
from datagen.dsp.angular import order_track
from datagen.dsp.measurement import ChainRanges, apply_chain, draw_chain

from datagen.validation import check_declared, declared

from ..errors import ArgumentError, WindowError
from .lines import COLUMN as MACHINE_COLUMN, SPEED_COLUMN

# The most a record is upsampled (target_fs; CWRU's 12 kHz to 25.6 kHz is 2.1 times).
MAX_UPSAMPLING = 4
NORMALIZATIONS = ("none", "window", "record")
CHANNEL_PREFERENCE = ("acc_bR1_y", "acc_bR1_x", "acc_bL1_y", "acc_bL1_x", "acc_c_y", "acc_c_x",
                      "acc_DE", "acc_FE", "acc_BA")
# What a method may read of a window besides its samples: which record it comes from
# and where (to group windows by record), its rate and its record's, and the machine's
# description (its shafts' speeds and every bearing with its lines). Never the fault
# columns: the evaluation holds them (diagnostics.evaluation.split_report).
INPUT_COLUMNS = ("record_index", "window_start", "record_fs", "window_fs", "n_samples",
                 SPEED_COLUMN, "lp_speed_hz", MACHINE_COLUMN)
# WindowArray.blocks: about this many samples (16 MB) a block: small enough to stay in
# memory the process has already touched, large enough for a batch of the CNN.
BLOCK_SAMPLES = 1 << 22
_TINY = 1e-30
TACHO_COLUMN = "tacho_hz"


def is_finite_number(value) -> bool:
    """A real, finite number (not a bool, not a string)."""
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, bool) and math.isfinite(value))


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _channels(where: str, value) -> tuple[str, ...] | None:
    channels = (value,) if isinstance(value, str) else tuple(value)
    if not channels or len(set(channels)) != len(channels):
        raise ArgumentError(f"{where} = {list(channels)!r}: expected distinct channel names")
    for name in channels:
        if not isinstance(name, str) or not name.startswith(CHANNEL_PREFIX):
            raise ArgumentError(f"channel {name!r}: channel names start with {CHANNEL_PREFIX!r}")
    return channels


def _length(where: str, value) -> int:
    if not (_is_int(value) and value >= 2):
        raise ArgumentError(f"{where} = {value!r}: expected an integer >= 2 (samples)")
    return value


def _positive(what: str, low: float = 0.0):
    def check(where: str, value) -> float:
        if not (is_finite_number(value) and (value >= low if low else value > 0)):
            raise ArgumentError(f"{where} = {value!r}: expected {what}")
        return value
    return check


@dataclass(frozen=True)
class WindowSpec:
    """How windows are cut from a record; every option declared once (its check and its
    --help line: the train command's options are made from them).

    channels: channel column names (None: chosen for the dataset, see
    :meth:`for_dataset`); length, overlap: window length and overlap of consecutive
    windows, in samples at the window's rate (0 <= overlap < length; length None: the
    method chooses it from the dataset when it is fitted); normalization: ``none``,
    ``window`` (z-score of each window and channel) or ``record`` (standardize each
    channel of a whole record); target_fs: resample each record to this rate in Hz
    first (None: keep each record's own); samples_per_rev: resample each record to
    this many samples per revolution of the reference shaft (hp_speed_hz) instead
    (order tracking: a kinematic frequency then falls on the same bin at every speed;
    the window's rate is samples_per_rev x speed, within 0.1 %, dsp.order_rate; a
    record whose speed varies, with a tachometer trace tacho_hz, is tracked along
    that trace: see :func:`record_windows`); highpass_hz: high-pass each record above
    this frequency first (zero-phase Butterworth, order 4 per pass), e.g. to drop the
    shaft harmonics, whose level follows the speed and carries no defect (None: off);
    track: with target_fs, a record with a tachometer trace is re-gridded at equal steps
    of shaft angle, target_fs / its mean speed samples a revolution, so that at its
    mean speed it is at target_fs and a line that follows the shaft stays on its bin.
    A bad value raises ArgumentError naming it.
    """

    channels: tuple[str, ...] | None = declared(
        tuple, check=_channels, optional=True, default=None,
        doc="comma-separated channel columns (default: the dataset's first preferred "
            "channel; envelope: both seats' vertical channels)")
    # 8192 samples: the validation split's choice for the CNN and the feature baselines
    # (docs/benchmarks.md).
    length: int | None = declared(
        int, check=_length, optional=True, default=8192,
        doc="window length in samples (default 8192; envelope: the shortest train or val "
            "record, up to 65536)")
    overlap: int = declared(int, default=0, doc="window overlap in samples (default 0)")
    normalization: str = declared(str, choices=NORMALIZATIONS, default="none",
                                  doc="z-score of each window, each record, or none "
                                      "(default: the method's own: window for cnn)")
    target_fs: float | None = declared(float, optional=True, default=None,
                                       check=_positive("a positive rate in Hz"),
                                       doc="resample records to this rate (Hz)")
    samples_per_rev: float | None = declared(
        float, optional=True, default=None,
        check=_positive("a number >= 4 (samples per shaft revolution)", low=4),
        doc="order tracking: resample records to this many samples per revolution of the "
            "HP (tachometer) shaft, instead of a target rate")
    highpass_hz: float | None = declared(float, optional=True, default=None,
                                         check=_positive("a positive frequency in Hz"),
                                         doc="high-pass records above this frequency (Hz) "
                                             "before windowing")
    track: bool = declared(bool, default=False,
                           doc="with a target rate: order-track each record with a "
                               "tachometer trace at its mean speed, so that its lines stay "
                               "sharp through a ramp")

    def __post_init__(self) -> None:
        check_declared(self, ArgumentError)
        top = None if self.length is None else self.length - 1
        if not (_is_int(self.overlap) and self.overlap >= 0 and (top is None
                                                                  or self.overlap <= top)):
            raise ArgumentError(f"overlap = {self.overlap!r}: expected an integer in "
                                f"[0, {'length - 1' if top is None else top}] (samples)")
        if self.samples_per_rev is not None and self.target_fs is not None:
            raise ArgumentError("target_fs and samples_per_rev: give one of them, not both")
        if self.track and self.target_fs is None:
            raise ArgumentError("track: order tracking at the mean speed needs a target_fs")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (channels as a list)."""
        out = asdict(self)
        out["channels"] = None if self.channels is None else list(self.channels)
        return out

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> "WindowSpec":
        """From :meth:`to_dict`'s form; a field it lacks takes its default (a run
        saved before the field existed), an unknown one is an ArgumentError."""
        if not isinstance(values, dict):
            raise ArgumentError(f"window = {str(values)[:60]}: expected a table of "
                                + ", ".join(f.name for f in fields(cls)))
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ArgumentError(f"window option {unknown[0]!r}: expected one of "
                                + ", ".join(sorted(known)))
        return cls(**values)

    def replace(self, **changes) -> "WindowSpec":
        return replace(self, **changes)

    def window_fs(self, record_fs: float, speed_hz: float | None = None) -> float:
        """The rate (Hz) the windows of a record at ``record_fs`` are cut at: record_fs,
        target_fs, or with samples_per_rev the dsp.order_rate at the shaft's
        speed_hz."""
        if self.samples_per_rev is not None:
            return order_rate(record_fs, float(np.nan if speed_hz is None else speed_hz),
                              self.samples_per_rev)
        return float(record_fs if self.target_fs is None else self.target_fs)

    def for_dataset(self, dataset: DatasetInfo, partial: bool = False) -> "WindowSpec":
        """This spec with the channels of ``dataset`` to use, so that methods carry
        across machines: None takes the dataset's first preferred channel; a single
        trained channel that the dataset lacks maps to that one too (acc_bR1_y on
        simulated data to acc_DE on CWRU). With ``partial`` (a method that takes any
        number of channels), the channels the dataset has are kept, or its first
        preferred one if none."""
        available = dataset.channels
        preferred = [c for c in CHANNEL_PREFERENCE if c in available][:1] or available[:1]
        wanted = list(self.channels or preferred)
        if all(c in available for c in wanted):
            channels = wanted
        elif partial or len(wanted) == 1:
            channels = ([c for c in wanted if c in available] if partial else []) or preferred
        else:
            missing = [c for c in wanted if c not in available]
            raise WindowError(f"{dataset.root}: no channel {missing[0]!r}; it has "
                              + ", ".join(available))
        return self.replace(channels=tuple(channels))

    def require_channels(self, dataset: DatasetInfo) -> None:
        """For training: every channel asked for is in the dataset (the mapping of
        :meth:`for_dataset` is for applying a trained method to another machine)."""
        missing = [c for c in self.channels or () if c not in dataset.channels]
        if missing:
            raise WindowError(f"{dataset.root}: no channel {missing[0]!r}; it has "
                              + ", ".join(dataset.channels))


NOT_DIAGNOSED = -1      # the label of a fault kind that the methods do not tell apart


def encode_labels(fault_types: Iterable[str]) -> np.ndarray:
    """fault_type strings -> (n,) int64 indices into CLASSES, NOT_DIAGNOSED for a fault
    kind of the vocabulary that is not one of them (a cage fault); WindowError for any
    other."""
    index = {name: i for i, name in enumerate(CLASSES)}
    out = []
    for name in fault_types:
        if name in index:
            out.append(index[name])
        elif name in FAULT_TYPES:
            out.append(NOT_DIAGNOSED)
        else:
            raise WindowError(f"fault_type {name!r}: expected one of " + ", ".join(CLASSES))
    return np.asarray(out, dtype=np.int64)


def _standardize(x: np.ndarray) -> np.ndarray:
    """z-score along the last axis (numpy's mean and std, one pass less); a constant
    stays at zero."""
    centred = x - x.mean(axis=-1, keepdims=True)
    std = np.sqrt(np.square(centred).sum(axis=-1, keepdims=True) / x.shape[-1])
    return np.divide(centred, np.where(std > _TINY, std, 1.0), out=centred)


def window_starts(n_samples: int, length: int, overlap: int = 0) -> np.ndarray:
    """First sample of every whole window of ``length`` with ``overlap`` in n_samples."""
    if n_samples < length:
        return np.zeros(0, dtype=np.int64)
    return np.arange(0, n_samples - length + 1, length - overlap, dtype=np.int64)


def _check_rates(record_fs: float, window_fs: float, spec: WindowSpec) -> None:
    if spec.highpass_hz is not None and spec.highpass_hz >= record_fs / 2:
        raise WindowError(f"highpass_hz = {spec.highpass_hz:g}: at or above fs/2 = "
                          f"{record_fs / 2:g} Hz of a record")
    if window_fs > MAX_UPSAMPLING * record_fs:
        raise WindowError(f"a rate of {window_fs:g} Hz is more than {MAX_UPSAMPLING} times a "
                          f"record's fs ({record_fs:g} Hz): upsampling adds nothing but memory")


def _track(x: np.ndarray, record_fs: float, window_fs: float, samples_per_rev: float,
           tacho_hz: np.ndarray) -> np.ndarray:
    """x (c, n) at record_fs, resampled to the mean order rate window_fs (polyphase, so
    that nothing aliases) and then re-gridded at equal steps of shaft angle along the
    tachometer trace (n,) Hz; as many samples as the resampling alone gives, so that
    a record's window count does not depend on its speed's wander."""
    m = resampled_length(x.shape[-1], record_fs, window_fs)
    x = resample(x, record_fs, window_fs) if window_fs != record_fs else x
    t = np.arange(x.shape[-1]) / window_fs
    speed = np.interp(t, np.arange(len(tacho_hz)) / record_fs, tacho_hz)
    tracked = order_track(x, window_fs, speed, samples_per_rev)[..., :m]
    if tracked.shape[-1] < m:       # a revolution's fraction short: hold the last sample
        tracked = np.pad(tracked, [(0, 0), (0, m - tracked.shape[-1])], mode="edge")
    return tracked


def record_windows(signal: np.ndarray, record_fs: float, spec: WindowSpec,
                   speed_hz: float | None = None, tacho_hz: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, float]:
    """Cut one record into windows.

    signal: (c, n) samples at record_fs Hz; speed_hz: the reference shaft's (mean)
    speed (Hz), needed with spec.samples_per_rev; tacho_hz: its speed at every sample
    (n,) Hz where it varies (None: constant), followed by spec.samples_per_rev.
    Returns windows (k, c, length) float32, their first samples (k,) in the
    (resampled) record, and the windows' rate in Hz. A record shorter than one window
    gives k = 0. Where nothing is to be computed (no filter, resampling or
    normalization) the windows are a view of ``signal``.
    """
    try:
        window_fs = spec.window_fs(record_fs, speed_hz)
        _check_rates(record_fs, window_fs, spec)
    except SignalError as err:
        raise WindowError(str(err)) from None
    plain = (spec.highpass_hz is None and window_fs == record_fs
             and spec.normalization == "none")
    x = np.asarray(signal, dtype=np.float32 if plain else np.float64)
    try:
        if spec.highpass_hz is not None:
            x = bandpass(x, record_fs, spec.highpass_hz, record_fs / 2)
        if spec.samples_per_rev is not None and tacho_hz is not None:
            x = _track(x, record_fs, window_fs, spec.samples_per_rev,
                       np.asarray(tacho_hz, dtype=np.float64))
        elif spec.track and tacho_hz is not None:
            x = _track(x, record_fs, window_fs, window_fs / float(speed_hz),
                       np.asarray(tacho_hz, dtype=np.float64))
        elif window_fs != record_fs:
            x = resample(x, record_fs, window_fs)
    except SignalError as err:
        raise WindowError(str(err)) from None
    if spec.normalization == "record":
        x = _standardize(x)
    starts = window_starts(x.shape[-1], spec.length, spec.overlap)
    if len(starts) == 0:
        return np.zeros((0, x.shape[0], spec.length), dtype=np.float32), starts, window_fs
    windows = np.lib.stride_tricks.sliding_window_view(x, spec.length, axis=-1)
    windows = windows[:, starts].transpose(1, 0, 2)
    if plain:
        return windows, starts, window_fs
    if spec.normalization == "window":
        windows = _standardize(windows)
    return np.ascontiguousarray(windows, dtype=np.float32), starts, window_fs


def with_chains(signal: np.ndarray, fs: float, rng: np.random.Generator,
                ranges: ChainRanges = ChainRanges()) -> np.ndarray:
    """signal (c, n) at fs Hz through a measurement chain drawn anew for each channel
    (docs/model.md §10.4, :mod:`datagen.dsp.measurement`): resonances, a high-pass, a gain,
    as the simulator draws them; so one stored dataset gives many chains."""
    try:
        return np.stack([apply_chain(channel, fs, draw_chain(rng, fs, ranges))
                         for channel in np.asarray(signal, dtype=np.float64)])
    except SignalError as err:
        raise WindowError(f"measurement-chain augmentation: {err}") from None


@dataclass
class RecordWindows:
    """The windows of one record: its index, label, windows (k, c, length), their
    first samples (k,) and rate (Hz)."""

    index: int
    label: int
    windows: np.ndarray
    starts: np.ndarray
    window_fs: float


def inputs_of(meta: pd.DataFrame, labels: Sequence[str] = ()) -> pd.DataFrame:
    """The columns of a window table (meta) that a method may read: INPUT_COLUMNS, and
    the truth columns ``labels`` that its fit declares (Method.FIT_LABELS)."""
    return meta[[c for c in (*INPUT_COLUMNS, *labels) if c in meta]]


class WindowArray:
    """The windows of a dataset's split as an array-like of shape (n, c, length),
    read from the shards when asked for: whole (``np.asarray``), block by block
    (:meth:`blocks`) or record by record (:meth:`iter_records`), always in record
    order. ``records`` lists the split's records (record_index, their scalar columns,
    label, window_fs and how many windows each gives: a record too short for one
    gives none); what a method is given is :meth:`restricted` to its inputs."""

    def __init__(self, dataset: DatasetInfo, split: str | Sequence[str] | None,
                 spec: WindowSpec):
        if spec.length is None or spec.channels is None:
            raise ArgumentError("windows need a length and channels (WindowSpec.for_dataset)")
        self.dataset, self.split, self.spec = dataset, split_names(split), spec
        dataset.resolve_channels(spec.channels, CHANNEL_PREFERENCE)
        self.units = dataset.units(self.split)
        self.records = self._record_table()

    def restricted(self, labels: Sequence[str] | None = None) -> "WindowArray":
        """The same windows with a records table of inputs only (INPUT_COLUMNS), as a
        method is given them: with ``labels`` (training) their label and the truth
        columns named, without (None: deciding) every label -1."""
        view = copy.copy(self)
        keep = [c for c in (*INPUT_COLUMNS, *(labels or ()), "fs", "n_windows")
                if c in self.records]
        view.records = self.records[list(dict.fromkeys(keep))].copy()
        view.records["label"] = self.records["label"] if labels is not None else -1
        return view

    def _record_table(self) -> pd.DataFrame:
        columns = self.dataset.scalar_names
        frames = [batch.to_pandas() for unit in self.units
                  for batch in self.dataset.unit_batches(unit, columns, self.split, 1 << 16)]
        records = pd.concat(frames, ignore_index=True)
        records.insert(0, "record_index", np.arange(len(records)))
        if MACHINE_COLUMN in records:
            records[MACHINE_COLUMN] = [machine_of(m) for m in records[MACHINE_COLUMN]]
        if self.spec.samples_per_rev is not None and SPEED_COLUMN not in records:
            raise WindowError(f"{self.dataset.root}: order tracking needs the column "
                              f"{SPEED_COLUMN}")
        records["label"] = encode_labels(records["fault_type"])
        speeds = records[SPEED_COLUMN] if SPEED_COLUMN in records else [None] * len(records)
        rates, counts = [], []
        for record_id, n, fs, speed in zip(records["record_id"], records["n_samples"],
                                           records["fs"], speeds):
            try:
                rate = self.spec.window_fs(float(fs), speed)
                _check_rates(float(fs), rate, self.spec)
                length = resampled_length(int(n), float(fs), rate)
            except (SignalError, WindowError) as err:
                raise WindowError(f"record {record_id!r}: {err}") from None
            rates.append(rate)
            counts.append(len(window_starts(length, self.spec.length, self.spec.overlap)))
        records["window_fs"] = rates
        # A fault kind the methods do not tell apart gives no window (counted apart).
        records["n_windows"] = np.where(records["label"] == NOT_DIAGNOSED, 0,
                                        np.asarray(counts, dtype=np.int64))
        return records

    @property
    def shape(self) -> tuple[int, int, int]:
        return int(self.records["n_windows"].sum()), len(self.spec.channels), self.spec.length

    def __len__(self) -> int:
        return self.shape[0]

    @property
    def labels(self) -> np.ndarray:
        """(n,) int64 label of every window."""
        return np.repeat(self.records["label"].to_numpy(), self.records["n_windows"].to_numpy())

    def meta(self) -> pd.DataFrame:
        """One row per window: its record's scalar columns (``fs`` as record_fs),
        record_index, window_start (first sample, at the window's rate) and window_fs."""
        records = self.records.drop(columns=["label", "n_windows"]).rename(
            columns={"fs": "record_fs"})
        repeat = self.records["n_windows"].to_numpy()
        meta = records.loc[records.index.repeat(repeat)].reset_index(drop=True)
        meta["window_start"] = np.concatenate(
            [np.arange(k, dtype=np.int64) * (self.spec.length - self.spec.overlap)
             for k in repeat] or [np.zeros(0, dtype=np.int64)])
        return meta

    def iter_records(self, units: Iterable[int] | None = None,
                     keep: Callable[[int], bool] = lambda index: True,
                     batch_size: int = 16,
                     transform: Callable[[int, np.ndarray, float], np.ndarray] | None = None
                     ) -> Iterator[RecordWindows]:
        """The windows of every kept record of the given units (indices into
        ``units``; default all), in order, ``batch_size`` records read at a time;
        ``transform(record_index, signal (c, n), fs)`` changes a record's signal
        before it is cut (an augmentation: :func:`with_chains`)."""
        tracked = self.spec.samples_per_rev is not None or self.spec.track
        speed = [SPEED_COLUMN] if tracked else []
        tacho = [TACHO_COLUMN] if tracked and TACHO_COLUMN in self.dataset.schema.names else []
        columns = list(dict.fromkeys(["record_id", "fs", "n_samples", *speed, *tacho,
                                      *self.spec.channels]))
        scalars = [c for c in columns if c not in self.spec.channels and c != TACHO_COLUMN]
        labels = self.records["label"].to_numpy()
        counts = self.records["n_windows"].to_numpy()     # none: not even read
        chosen = [self.units[u] for u in (range(len(self.units)) if units is None else units)]

        def read(unit) -> list:
            return list(self.dataset.unit_batches(unit, columns, self.split, batch_size))

        for unit, batches in zip(chosen, read_ahead(read(unit) for unit in chosen)):
            index = unit.first
            for batch in batches:
                meta = batch.select(scalars).to_pylist()
                traces = batch.column(TACHO_COLUMN) if tacho else None
                for row, signal in enumerate(record_signals(batch, self.spec.channels)):
                    if keep(index) and counts[index]:
                        if transform is not None:
                            signal = transform(index, signal, meta[row]["fs"])
                        trace = None
                        if traces is not None and traces[row].is_valid:
                            trace = traces[row].values.to_numpy(zero_copy_only=False)
                        try:
                            windows, starts, fs = record_windows(signal, meta[row]["fs"],
                                                                 self.spec,
                                                                 meta[row].get(SPEED_COLUMN),
                                                                 trace)
                        except WindowError as err:
                            raise WindowError(f"record {meta[row]['record_id']!r}: "
                                              f"{err}") from None
                        yield RecordWindows(index, int(labels[index]), windows, starts, fs)
                    index += 1

    def block_ranges(self, block_samples: int | None = BLOCK_SAMPLES
                     ) -> list[tuple[int, int, int, int]]:
        """(start, stop, first, end) of each block of whole records holding about
        ``block_samples`` samples (at least one record; None: all in one block):
        windows start:stop, those of records first:end."""
        n, c, length = self.shape
        per_block = n if block_samples is None else max(1, block_samples // (c * length))
        counts = self.records["n_windows"].to_numpy()
        offsets = np.concatenate([[0], np.cumsum(counts)])
        return [(int(offsets[first]), int(offsets[end]), first, end)
                for first, end in _block_records(counts, per_block)]

    def read_records(self, first: int, end: int) -> np.ndarray:
        """The windows (k, c, length) float32 of records first:end, reading only the
        units (row groups) that hold them."""
        units = [u for u, unit in enumerate(self.units)
                 if unit.first < end and unit.first + unit.count > first]
        parts = [rec.windows for rec in self.iter_records(units,
                                                          keep=lambda i: first <= i < end)
                 if len(rec.windows)]
        _, c, length = self.shape
        return np.concatenate(parts) if parts else np.zeros((0, c, length), np.float32)

    def reader(self) -> "WindowArray":
        """The same windows with no more of the records table than reading needs: a
        light copy to send to the processes that read blocks (:meth:`read_records`)."""
        view = copy.copy(self)
        view.records = self.records[["label", "n_windows"]].copy()
        return view

    def blocks(self, block_samples: int | None = BLOCK_SAMPLES
               ) -> Iterator[tuple[int, int, np.ndarray]]:
        """(start, stop, X[start:stop]) in blocks of whole records holding about
        ``block_samples`` samples (at least one record; None: all in one block)."""
        ranges = self.block_ranges(block_samples)
        for start, stop, first, end in ranges:
            yield start, stop, self.read_records(first, end)
        if not ranges:
            _, c, length = self.shape
            yield 0, 0, np.zeros((0, c, length), np.float32)

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        X = next(self.blocks(None))[2]
        return X if dtype is None else X.astype(dtype)


def _block_records(counts: np.ndarray, per_block: int) -> list[tuple[int, int]]:
    """Records first:end of each block, given every record's window count: a block
    closes at the first record that brings it to per_block windows or more (the last
    one at the last record with a window)."""
    bounds, first, size = [], 0, 0
    for index, count in enumerate(counts):
        size += int(count)
        if size >= per_block and size:
            bounds.append((first, index + 1))
            first, size = index + 1, 0
    if size:
        bounds.append((first, len(counts)))
    return bounds


def read_ahead(items: Iterator, depth: int = 1) -> Iterator:
    """The items of an iterator, the next ``depth`` of them produced in a thread while
    the caller works on the current one (Parquet decoding, numpy and torch let the
    other core run meanwhile). An error of the iterator comes out where its item would."""
    import queue
    import threading

    slots: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    done = object()

    def produce() -> None:
        try:
            for item in items:
                while not stop.is_set():
                    try:
                        slots.put((item, None), timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if stop.is_set():
                    return
            slots.put((done, None))
        except BaseException as err:      # handed to the consumer, raised there
            slots.put((done, err))

    worker = threading.Thread(target=produce, daemon=True)
    worker.start()
    try:
        while True:
            item, err = slots.get()
            if err is not None:
                raise err
            if item is done:
                return
            yield item
    finally:
        stop.set()
        worker.join()


def load_windows(dataset: str | Path | DatasetInfo, split: str | Sequence[str] | None,
                 spec: WindowSpec) -> tuple[WindowArray, np.ndarray, pd.DataFrame]:
    """The windows of a split, in record order: X a :class:`WindowArray` (n, c,
    length), y (n,) int64 indices into CLASSES, and meta, one row per window (see
    :meth:`WindowArray.meta`). ``spec`` gets the dataset's channels where it names
    none (:meth:`WindowSpec.for_dataset`). A split with records but no window long
    enough is a WindowError."""
    data = dataset if isinstance(dataset, DatasetInfo) else open_dataset(
        dataset, require_manifest=False)
    if spec.channels is None:
        spec = spec.for_dataset(data)
    X = WindowArray(data, split, spec)
    if len(X) == 0:
        resampled = "" if spec.target_fs is None and spec.samples_per_rev is None \
            else " once resampled"
        raise WindowError(f"{data.root}: no record of split {split!r} holds a window of "
                          f"{spec.length} samples{resampled} (--length)")
    return X, X.labels, X.meta()


def iter_blocks(X, meta: pd.DataFrame, block_samples: int | None = BLOCK_SAMPLES
                ) -> Iterator[tuple[np.ndarray, pd.DataFrame]]:
    """(X block, its meta rows) of windows X, a WindowArray (read block by block, the
    next block read while the caller works on the current one) or an array (n, c,
    length) (one block)."""
    if isinstance(X, WindowArray):
        for start, stop, block in read_ahead(X.blocks(block_samples)):
            yield block, meta.iloc[start:stop].reset_index(drop=True)
    else:
        yield np.asarray(X), meta.reset_index(drop=True)


__all__ = ["BLOCK_SAMPLES", "CHANNEL_PREFERENCE", "CLASSES", "DatasetError", "INPUT_COLUMNS",
           "NORMALIZATIONS", "RecordWindows", "WindowArray", "WindowSpec", "encode_labels",
           "inputs_of", "is_finite_number", "iter_blocks", "load_windows", "record_windows",
           "window_starts", "with_chains"]
