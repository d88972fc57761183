"""Windows cut from the records of a dataset at read time.

A dataset root holds ``records/part-NNNNN.parquet`` shards; one row is one record
(a simulation run at one noise level, or one measured file) with a full-length
float32 list column per channel (the columns named ``acc_*``). Windows are cut
inside one record, so the windows of one run never land in two splits.

Three readers share one code path: :class:`WindowDataset` streams windows for torch
without loading the dataset, :func:`window_blocks` yields the windows of a split as
numpy arrays block by block (how the methods score a split), :func:`load_windows`
returns them all at once (held in memory: for the splits a method fits on).
A record's index is its position among the selected records, in shard order
(files sorted by name, then row groups, then rows); :func:`record_table` lists
the records in that order.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from fractions import Fraction
import math
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as ds
from scipy.signal import resample_poly
import torch
from torch.utils.data import IterableDataset, get_worker_info

from datagen.dataset import (CHANNEL_PREFIX, FAULT_TYPE_NAMES, MANIFEST, PARQUET_FORMAT,
                             DatasetError, first_line, open_dataset)
from datagen.spectra import bandpass

# The most a record is upsampled (--target-fs; CWRU's 12 kHz to 25.6 kHz is 2.1 times).
MAX_UPSAMPLING = 4
CLASSES = tuple(FAULT_TYPE_NAMES.values())   # normal, inner, outer, rolling_element
SPLITS = ("train", "val", "test")
NORMALIZATIONS = ("none", "window", "record")
CHANNEL_PREFERENCE = ("acc_bR1_y", "acc_bR1_x", "acc_bL1_y", "acc_bL1_x", "acc_c_y", "acc_c_x",
                      "acc_DE", "acc_FE", "acc_BA")
REQUIRED_COLUMNS = ("record_id", "split", "fault_type", "fs")
# Order tracking follows the shaft a tachometer would watch, known for every record
# whatever its label: the HP shaft (the motor shaft on CWRU data).
SPEED_COLUMN = "hp_speed_hz"
MAX_RESAMPLE_DENOMINATOR = 10_000
ORDER_DENOMINATOR = 1000
ORDER_RATE_TOLERANCE = 1e-3
_TINY = 1e-30


def _columns(schema: pa.Schema) -> dict[str, pa.DataType]:
    """A shard's columns by name (their order does not matter)."""
    return {field.name: field.type for field in schema}


def is_finite_number(value) -> bool:
    """A real, finite number (not a bool, not a string)."""
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, bool) and math.isfinite(value))


@dataclass(frozen=True)
class WindowSpec:
    """How windows are cut from a record.

    channels: channel column names (None: the first of CHANNEL_PREFERENCE that the
    dataset has); length, overlap: window length and overlap of consecutive windows,
    in samples (0 <= overlap < length); normalization: ``none``, ``window`` (z-score
    of each window and channel) or ``record`` (standardize each channel of a whole
    record); target_fs: resample each record to this rate in Hz first (None: keep
    each record's own fs); samples_per_rev: resample each record to this many samples
    per revolution of the shaft in SPEED_COLUMN instead (order tracking at constant
    speed: a kinematic frequency then falls on the same bin at every speed; the
    windows' rate is samples_per_rev x speed, within 0.1 %, see order_rate); highpass_hz: high-pass
    each record above this frequency first (zero-phase Butterworth, order 4 per
    pass), e.g. to drop the shaft harmonics, whose level follows the speed and
    carries no defect (None: off).
    """

    channels: tuple[str, ...] | None = None
    length: int = 2048
    overlap: int = 0
    normalization: str = "none"
    target_fs: float | None = None
    samples_per_rev: float | None = None
    highpass_hz: float | None = None

    def __post_init__(self) -> None:
        if self.channels is not None:
            channels = (self.channels,) if isinstance(self.channels, str) else tuple(self.channels)
            if not channels or len(set(channels)) != len(channels):
                raise DatasetError(f"channels = {list(channels)!r}: expected distinct channel names")
            for name in channels:
                if not isinstance(name, str) or not name.startswith(CHANNEL_PREFIX):
                    raise DatasetError(f"channel {name!r}: channel names start with {CHANNEL_PREFIX!r}")
            object.__setattr__(self, "channels", channels)
        if isinstance(self.length, bool) or not isinstance(self.length, (int, np.integer)) \
                or self.length < 2:
            raise DatasetError(f"length = {self.length!r}: expected an integer >= 2 (samples)")
        if isinstance(self.overlap, bool) or not isinstance(self.overlap, (int, np.integer)) \
                or not 0 <= self.overlap < self.length:
            raise DatasetError(f"overlap = {self.overlap!r}: expected an integer in "
                               f"[0, {self.length - 1}] (samples)")
        if self.normalization not in NORMALIZATIONS:
            raise DatasetError(f"normalization = {self.normalization!r}: expected one of "
                               + ", ".join(NORMALIZATIONS))
        if self.target_fs is not None and not (is_finite_number(self.target_fs) and self.target_fs > 0):
            raise DatasetError(f"target_fs = {self.target_fs!r}: expected a positive rate in Hz")
        if self.samples_per_rev is not None:
            if not (is_finite_number(self.samples_per_rev) and self.samples_per_rev >= 4):
                raise DatasetError(f"samples_per_rev = {self.samples_per_rev!r}: expected a "
                                   "number >= 4 (samples per shaft revolution)")
            if self.target_fs is not None:
                raise DatasetError("target_fs and samples_per_rev: give one of them, not both")
        if self.highpass_hz is not None and not (is_finite_number(self.highpass_hz)
                                                 and self.highpass_hz > 0):
            raise DatasetError(f"highpass_hz = {self.highpass_hz!r}: expected a positive "
                               "frequency in Hz")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (channels as a list)."""
        out = asdict(self)
        out["channels"] = None if self.channels is None else list(self.channels)
        return out


def encode_labels(fault_types: Iterable[str]) -> np.ndarray:
    """fault_type strings -> (n,) int64 indices into CLASSES; DatasetError for another name."""
    index = {name: i for i, name in enumerate(CLASSES)}
    out = []
    for name in fault_types:
        if name not in index:
            raise DatasetError(f"fault_type {name!r}: expected one of " + ", ".join(CLASSES))
        out.append(index[name])
    return np.asarray(out, dtype=np.int64)


def resample(signal: np.ndarray, fs: float, target_fs: float) -> np.ndarray:
    """Resample (..., n) samples at ``fs`` Hz to ``target_fs`` Hz along the last axis
    (polyphase, scipy.signal.resample_poly); the length becomes ceil(n * up / down)."""
    if fs == target_fs:
        return signal
    frac = _resample_ratio(fs, target_fs)
    return resample_poly(signal, frac.numerator, frac.denominator, axis=-1)


def resampled_length(n_samples: int, fs: float, target_fs: float) -> int:
    """Samples of a record of n_samples at fs Hz once :func:`resample`d to target_fs."""
    if fs == target_fs:
        return int(n_samples)
    frac = _resample_ratio(fs, target_fs)
    return -(-int(n_samples) * frac.numerator // frac.denominator)


def _resample_ratio(fs: float, target_fs: float) -> Fraction:
    ratio = target_fs / fs
    frac = Fraction(ratio).limit_denominator(MAX_RESAMPLE_DENOMINATOR)
    if abs(float(frac) - ratio) > 1e-9 * ratio:
        raise DatasetError(f"cannot resample {fs:g} Hz to {target_fs:g} Hz: the ratio is not a "
                           f"fraction with a denominator <= {MAX_RESAMPLE_DENOMINATOR}")
    return frac


def window_rate(fs: float, target_fs: float | None, samples_per_rev: float | None,
                speed_hz: float | None = None) -> float:
    """The rate (Hz) that :func:`record_windows` cuts a record at fs Hz at: fs,
    target_fs, or with samples_per_rev the :func:`order_rate` at the shaft's speed_hz."""
    if samples_per_rev is not None:
        return order_rate(fs, float(np.nan if speed_hz is None else speed_hz), samples_per_rev)
    return float(fs if target_fs is None else target_fs)


def order_rate(fs: float, speed_hz: float, samples_per_rev: float) -> float:
    """The rate (Hz) that :func:`record_windows` resamples a record at fs Hz with its
    shaft at speed_hz to, for samples_per_rev: fs times the nearest fraction with a
    denominator <= ORDER_DENOMINATOR, which must lie within ORDER_RATE_TOLERANCE
    (relative) of samples_per_rev x speed_hz (typically within 1e-5)."""
    if not (np.isfinite(speed_hz) and speed_hz > 0):
        raise DatasetError(f"{SPEED_COLUMN} = {speed_hz!r}: order tracking needs a positive "
                           "shaft speed")
    wanted = samples_per_rev * speed_hz
    frac = Fraction(wanted / fs).limit_denominator(ORDER_DENOMINATOR)
    rate = fs * frac.numerator / frac.denominator
    if frac == 0 or abs(rate / wanted - 1) > ORDER_RATE_TOLERANCE:
        raise DatasetError(f"cannot order-track {fs:g} Hz to {samples_per_rev:g} samples per "
                           f"revolution at {speed_hz:g} Hz: {wanted:g} Hz is too far below fs")
    return rate


def _standardize(x: np.ndarray) -> np.ndarray:
    """z-score along the last axis; a constant stays at zero."""
    std = x.std(axis=-1, keepdims=True)
    return (x - x.mean(axis=-1, keepdims=True)) / np.where(std > _TINY, std, 1.0)


def window_starts(n_samples: int, length: int, overlap: int = 0) -> np.ndarray:
    """First sample of every whole window of ``length`` with ``overlap`` in n_samples."""
    if n_samples < length:
        return np.zeros(0, dtype=np.int64)
    return np.arange(0, n_samples - length + 1, length - overlap, dtype=np.int64)


def record_windows(signal: np.ndarray, fs: float, spec: WindowSpec,
                   speed_hz: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Cut one record into windows.

    signal: (c, n) samples at fs Hz; speed_hz: the shaft speed (Hz), needed with
    spec.samples_per_rev. Returns windows (k, c, length) float32, their first samples
    (k,) in the (resampled) record, and the windows' fs in Hz. A record shorter than
    one window gives k = 0.
    """
    x = np.asarray(signal, dtype=np.float64)
    if spec.highpass_hz is not None:
        if spec.highpass_hz >= fs / 2:
            raise DatasetError(f"highpass_hz = {spec.highpass_hz:g}: at or above fs/2 = "
                               f"{fs / 2:g} Hz of a record")
        x = bandpass(x, fs, spec.highpass_hz, fs / 2)
    out_fs = window_rate(fs, spec.target_fs, spec.samples_per_rev, speed_hz)
    if out_fs > MAX_UPSAMPLING * fs:
        raise DatasetError(f"a rate of {out_fs:g} Hz is more than {MAX_UPSAMPLING} times a "
                           f"record's fs ({fs:g} Hz): upsampling adds nothing but memory")
    if out_fs != fs:
        x = resample(x, fs, out_fs)
    if spec.normalization == "record":
        x = _standardize(x)
    starts = window_starts(x.shape[-1], spec.length, spec.overlap)
    if len(starts) == 0:
        return np.zeros((0, x.shape[0], spec.length), dtype=np.float32), starts, out_fs
    windows = np.lib.stride_tricks.sliding_window_view(x, spec.length, axis=-1)
    windows = windows[:, starts].transpose(1, 0, 2)
    if spec.normalization == "window":
        windows = _standardize(windows)
    return np.ascontiguousarray(windows, dtype=np.float32), starts, out_fs


def shard_paths(root: str | Path) -> list[Path]:
    """The record shards of a dataset: those its manifest.json lists, each of which
    must exist, or without a manifest (shards written by another tool) every
    ``<root>/records/*.parquet``, sorted by name."""
    root = Path(root)
    if (root / MANIFEST).is_file():
        paths = open_dataset(root).shard_paths
        for path in paths:
            if not path.is_file():
                raise DatasetError(f"{path}: listed in {MANIFEST} but missing")
        return paths
    folder = root / "records"
    if not folder.is_dir():
        raise DatasetError(f"{root}: not a dataset (no records/ folder)")
    paths = sorted(folder.glob("*.parquet"))
    if not paths:
        raise DatasetError(f"{folder}: no .parquet shards")
    return paths


def _split_names(split: str | Sequence[str] | None) -> tuple[str, ...] | None:
    if split is None:
        return None
    names = (split,) if isinstance(split, str) else tuple(split)
    for name in names:
        if name not in SPLITS:
            raise DatasetError(f"split {name!r}: expected one of " + ", ".join(SPLITS))
    return names


class _Records:
    """The selected records of a dataset, as row-group units with their first record index."""

    def __init__(self, root: str | Path, split: str | Sequence[str] | None):
        self.root = Path(root)
        self.splits = _split_names(split)
        paths = shard_paths(root)
        self.filter = None if self.splits is None else ds.field("split").isin(list(self.splits))
        self.units: list[tuple[ds.Fragment, int]] = []
        total = 0
        for path in paths:
            try:
                dataset = ds.dataset(str(path), format=PARQUET_FORMAT)
                if path == paths[0]:
                    self.schema = dataset.schema
                    self._check_schema(path)
                elif _columns(dataset.schema) != _columns(self.schema):
                    raise DatasetError(f"{path}: its columns differ from those of "
                                       f"{paths[0].name}")
                for fragment in next(iter(dataset.get_fragments())).split_by_row_group():
                    count = fragment.count_rows(filter=self.filter)
                    if count:
                        self.units.append((fragment, total))
                        total += count
            except (pa.ArrowException, OSError) as exc:
                raise DatasetError(f"{path}: cannot read the shard: {first_line(exc)}") from None
        self.n_records = total
        if total == 0:
            what = "records" if self.splits is None else f"records in split {'/'.join(self.splits)}"
            raise DatasetError(f"{root}: no {what}")

    def _check_schema(self, path: Path) -> None:
        missing = [c for c in REQUIRED_COLUMNS if c not in self.schema.names]
        if missing:
            raise DatasetError(f"{path}: missing column(s) " + ", ".join(missing))
        if not self.channel_names:
            raise DatasetError(f"{path}: no channel columns (named {CHANNEL_PREFIX}*)")
        fs_type = self.schema.field("fs").type
        if not (pa.types.is_floating(fs_type) or pa.types.is_integer(fs_type)):
            raise DatasetError(f"{path}: column fs holds {fs_type}, not sampling rates")

    @property
    def channel_names(self) -> list[str]:
        return [n for n in self.schema.names if n.startswith(CHANNEL_PREFIX)]

    @property
    def scalar_names(self) -> list[str]:
        return [n for n in self.schema.names if not n.startswith(CHANNEL_PREFIX)]

    def resolve_channels(self, channels: Sequence[str] | None) -> tuple[str, ...]:
        """The given channels, checked against the schema, or the default one."""
        available = self.channel_names
        if channels is None:
            preferred = [c for c in CHANNEL_PREFERENCE if c in available]
            return (preferred[0] if preferred else available[0],)
        for name in channels:
            if name not in available:
                raise DatasetError(f"channel {name!r} is not in {self.root}; available: "
                                   + ", ".join(available))
        return tuple(channels)

    def batches(self, unit: int, columns: list[str], batch_size: int) -> Iterator[pa.RecordBatch]:
        fragment = self.units[unit][0]
        scanner = ds.Scanner.from_fragment(fragment, schema=self.schema, columns=columns,
                                           filter=self.filter, batch_size=batch_size)
        try:
            yield from scanner.to_batches()
        except (pa.ArrowException, OSError) as exc:
            raise DatasetError(f"{fragment.path}: cannot read the shard: {first_line(exc)}") from None


def _signals(batch: pa.RecordBatch, channels: Sequence[str]) -> list[np.ndarray]:
    """The (c, n) float32 signal of every row of a batch."""
    per_channel = []
    for name in channels:
        column = batch.column(name)
        if column.null_count:
            raise DatasetError(f"channel {name!r} has a null signal")
        flat = column.flatten().to_numpy(zero_copy_only=False)
        lengths = pc.list_value_length(column).to_numpy(zero_copy_only=False)
        per_channel.append(np.split(flat, np.cumsum(lengths)[:-1]))
    out = []
    for row in range(batch.num_rows):
        lengths = {len(per_channel[c][row]) for c in range(len(channels))}
        if len(lengths) != 1:
            raise DatasetError(f"record {batch.column('record_id')[row].as_py()!r}: channels "
                               "of different lengths")
        out.append(np.stack([per_channel[c][row] for c in range(len(channels))]))
    return out


@dataclass
class _RecordWindows:
    index: int
    label: int
    windows: np.ndarray
    starts: np.ndarray
    fs: float
    meta: dict[str, Any]


def _iter_windows(records: _Records, spec: WindowSpec, channels: tuple[str, ...],
                  scalars: list[str], units: Iterable[int], keep: Callable[[int], bool],
                  batch_size: int) -> Iterator[_RecordWindows]:
    """The windows of every kept record of the given units, in order."""
    speed = [SPEED_COLUMN] if spec.samples_per_rev is not None else []
    if speed and SPEED_COLUMN not in records.schema.names:
        raise DatasetError(f"{records.root}: order tracking needs the column {SPEED_COLUMN}")
    columns = list(dict.fromkeys([*REQUIRED_COLUMNS, *speed, *scalars, *channels]))
    for unit in units:
        index = records.units[unit][1]
        for batch in records.batches(unit, columns, batch_size):
            meta = batch.select([c for c in columns if c not in channels]).to_pylist()
            labels = encode_labels(row["fault_type"] for row in meta)
            for row, signal in enumerate(_signals(batch, channels)):
                if keep(index):
                    try:
                        windows, starts, fs = record_windows(signal, meta[row]["fs"], spec,
                                                             meta[row].get(SPEED_COLUMN))
                    except DatasetError as err:
                        raise DatasetError(f"record {meta[row]['record_id']!r}: {err}") from None
                    yield _RecordWindows(index, int(labels[row]), windows, starts, fs, meta[row])
                index += 1


def _shuffled(items: Iterator, buffer_size: int, rng: np.random.Generator) -> Iterator:
    """Items in a random order, drawn from a buffer of at most buffer_size."""
    buffer = []
    for item in items:
        if len(buffer) < buffer_size:
            buffer.append(item)
            continue
        j = int(rng.integers(buffer_size))
        yield buffer[j]
        buffer[j] = item
    rng.shuffle(buffer)
    yield from buffer


class WindowDataset(IterableDataset):
    """Streams (window (c, length) float32 tensor, label int64 tensor, record index int64
    tensor) from the shards of ``root``, reading ``records_per_batch`` records at a time.

    split: a split name, a list of names, or None for every record. The other
    window options are those of :class:`WindowSpec`. shuffle: row groups in a random
    order and windows through a buffer of ``buffer_size``, seeded by ``seed`` and the
    epoch (:meth:`set_epoch`). Under a DataLoader with num_workers > 0 each worker
    reads its own row groups (or, with fewer row groups than workers, its own records).
    """

    def __init__(self, root: str | Path, split: str | Sequence[str] | None,
                 channels: Sequence[str] | None = None, length: int = 2048, overlap: int = 0,
                 normalization: str = "none", target_fs: float | None = None,
                 samples_per_rev: float | None = None, highpass_hz: float | None = None,
                 shuffle: bool = False, buffer_size: int = 4096, seed: int = 0,
                 records_per_batch: int = 16):
        super().__init__()
        if buffer_size < 1 or records_per_batch < 1:
            raise DatasetError(f"buffer_size = {buffer_size!r}, records_per_batch = "
                               f"{records_per_batch!r}: expected integers >= 1")
        self.records = _Records(root, split)
        self.channels = self.records.resolve_channels(
            None if channels is None else WindowSpec(channels=channels).channels)
        self.spec = WindowSpec(self.channels, length, overlap, normalization, target_fs,
                               samples_per_rev, highpass_hz)
        self.shuffle, self.buffer_size, self.seed = shuffle, buffer_size, seed
        self.records_per_batch = records_per_batch
        self.epoch = 0

    @property
    def n_records(self) -> int:
        return self.records.n_records

    def set_epoch(self, epoch: int) -> None:
        """Reseed the shuffling for this epoch (call before iterating)."""
        self.epoch = int(epoch)

    def __iter__(self) -> Iterator[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
        info = get_worker_info()
        worker, n_workers = (info.id, info.num_workers) if info is not None else (0, 1)
        units = list(range(len(self.records.units)))
        if self.shuffle:
            np.random.default_rng([self.seed, self.epoch]).shuffle(units)
        if len(units) >= n_workers:
            units, keep = units[worker::n_workers], (lambda index: True)
        else:
            keep = (lambda index: index % n_workers == worker)
        items = self._items(_iter_windows(self.records, self.spec, self.channels, [], units,
                                          keep, self.records_per_batch))
        if self.shuffle:
            items = _shuffled(items, self.buffer_size,
                              np.random.default_rng([self.seed, self.epoch, worker]))
        return items

    @staticmethod
    def _items(records: Iterator[_RecordWindows]):
        for rec in records:
            label, index = torch.tensor(rec.label), torch.tensor(rec.index)
            for window in rec.windows:
                yield torch.from_numpy(window), label, index


BLOCK_SAMPLES = 1 << 26     # window_blocks: about this many samples (256 MB float32) a block


def window_blocks(root: str | Path, split: str | Sequence[str] | None,
                  channels: Sequence[str] | None = None, length: int = 2048, overlap: int = 0,
                  normalization: str = "none", target_fs: float | None = None,
                  samples_per_rev: float | None = None, highpass_hz: float | None = None,
                  records_per_batch: int = 16, block_samples: int | None = BLOCK_SAMPLES
                  ) -> Iterator[tuple[np.ndarray, np.ndarray, pd.DataFrame]]:
    """The windows of :func:`load_windows`, in record order, in blocks of whole records
    holding about ``block_samples`` samples (at least one record; None: all in one
    block), so that a split is scored without holding it in memory: (X, y, meta) per
    block, as load_windows."""
    records = _Records(root, split)
    chosen = records.resolve_channels(None if channels is None else
                                      WindowSpec(channels=channels).channels)
    spec = WindowSpec(chosen, length, overlap, normalization, target_fs, samples_per_rev,
                      highpass_hz)
    per_block = None if block_samples is None \
        else max(1, block_samples // (len(chosen) * spec.length))
    blocks, labels, rows = [], [], []
    yielded = False
    for rec in _iter_windows(records, spec, chosen, records.scalar_names,
                             range(len(records.units)), lambda index: True, records_per_batch):
        k = len(rec.windows)
        blocks.append(rec.windows)
        labels.append(np.full(k, rec.label, dtype=np.int64))
        base = {**rec.meta, "record_index": rec.index, "source_fs": rec.meta["fs"], "fs": rec.fs}
        rows.extend({**base, "window_start": int(s)} for s in rec.starts)
        if per_block is not None and len(rows) >= per_block:
            yield np.concatenate(blocks), np.concatenate(labels), pd.DataFrame(rows)
            blocks, labels, rows, yielded = [], [], [], True
    if rows:
        yield np.concatenate(blocks), np.concatenate(labels), pd.DataFrame(rows)
    elif not yielded:
        rate = "" if target_fs is None and samples_per_rev is None else " once resampled"
        raise DatasetError(f"{root}: no record of split {split!r} holds a window of "
                           f"{spec.length} samples{rate} (--length)")


def load_windows(root: str | Path, split: str | Sequence[str] | None,
                 channels: Sequence[str] | None = None, length: int = 2048, overlap: int = 0,
                 normalization: str = "none", target_fs: float | None = None,
                 samples_per_rev: float | None = None, highpass_hz: float | None = None,
                 records_per_batch: int = 16) -> tuple[np.ndarray, np.ndarray, pd.DataFrame]:
    """Every window of a split, in record order, held in memory.

    Returns X (n, c, length) float32, y (n,) int64 indices into CLASSES, and meta: a
    DataFrame with one row per window holding every scalar column of its record
    (record_id, run_id, snr_db, speeds, fault fields, *_order, ...) plus
    record_index, window_start (first sample, in the resampled record) and fs (the
    window's rate in Hz; source_fs is the record's own). Same options as
    :class:`WindowDataset`; the windows are the ones it yields unshuffled.
    """
    X, y, meta = zip(*window_blocks(root, split, channels, length, overlap, normalization,
                                    target_fs, samples_per_rev, highpass_hz, records_per_batch,
                                    block_samples=None))
    return X[0], y[0], meta[0]


def record_table(root: str | Path, split: str | Sequence[str] | None = None) -> pd.DataFrame:
    """The scalar columns of the selected records, one row per record index."""
    records = _Records(root, split)
    columns = records.scalar_names
    batches = [batch for unit in range(len(records.units))
               for batch in records.batches(unit, columns, 1 << 16)]
    frame = pa.Table.from_batches(batches).to_pandas()
    frame.insert(0, "record_index", np.arange(len(frame)))
    return frame
