"""Windows for torch: a streaming dataset over a
:class:`~diagnostics.representations.windows.WindowArray` and a loader of in-memory
windows. Every item is (window (c, length) float32, its rate in Hz float64, label
int64[, record index int64]): a batch carries the rate of its windows, as torchaudio's
datasets carry their sample rate."""
from __future__ import annotations

import multiprocessing
from typing import Iterator

import numpy as np
import torch
from torch.utils.data import DataLoader, IterableDataset, TensorDataset, get_worker_info

from datagen.dsp.measurement import ChainRanges

from ..errors import ArgumentError
from ..representations.windows import RecordWindows, WindowArray, with_chains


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
    """Streams (window (c, length) float32 tensor, window rate (Hz) float64 tensor,
    label int64 tensor, record index int64 tensor) from a :class:`WindowArray`,
    reading ``records_per_batch`` records at a time.

    shuffle: shards in a random order and windows through a buffer of
    ``buffer_size``, seeded by ``seed`` and the epoch (:meth:`set_epoch`); chains: a
    measurement chain drawn from these ranges for every record and channel, seeded by
    ``seed``, the epoch and the record
    (:func:`diagnostics.representations.windows.with_chains`; None: the records as stored). Under a
    DataLoader with num_workers > 0 each worker reads its own shards (or, with fewer
    shards than workers, its own records).
    """

    def __init__(self, windows: WindowArray, shuffle: bool = False, buffer_size: int = 4096,
                 seed: int = 0, records_per_batch: int = 16,
                 chains: ChainRanges | None = None):
        super().__init__()
        if buffer_size < 1 or records_per_batch < 1:
            raise ArgumentError(f"buffer_size = {buffer_size!r}, records_per_batch = "
                                f"{records_per_batch!r}: expected integers >= 1")
        self.windows = windows
        self.shuffle, self.buffer_size, self.seed = shuffle, buffer_size, seed
        self.records_per_batch = records_per_batch
        self.chains = chains
        # Shared memory: the epoch reaches the persistent worker processes of a
        # DataLoader (whose copies of the dataset were made when they started).
        self._epoch = multiprocessing.get_context("forkserver").Value("q", 0, lock=False)

    @property
    def n_records(self) -> int:
        return len(self.windows.records)

    @property
    def epoch(self) -> int:
        return int(self._epoch.value)

    def set_epoch(self, epoch: int) -> None:
        """Reseed the shuffling for this epoch (call before iterating)."""
        self._epoch.value = int(epoch)

    def __iter__(self):
        info = get_worker_info()
        worker, n_workers = (info.id, info.num_workers) if info is not None else (0, 1)
        shards = self._shards()
        if self.shuffle:
            np.random.default_rng([self.seed, self.epoch]).shuffle(shards)
        if len(shards) >= n_workers:
            shards, keep = shards[worker::n_workers], (lambda index: True)
        else:
            keep = (lambda index: index % n_workers == worker)
        units = [unit for shard in shards for unit in shard]
        transform = None
        if self.chains is not None:
            epoch = self.epoch

            def transform(index: int, signal: np.ndarray, fs: float) -> np.ndarray:
                rng = np.random.default_rng([self.seed, epoch, index])
                return with_chains(signal, fs, rng, self.chains)
        items = self._items(self.windows.iter_records(units, keep, self.records_per_batch,
                                                      transform))
        if self.shuffle:
            items = _shuffled(items, self.buffer_size,
                              np.random.default_rng([self.seed, self.epoch, worker]))
        return items

    def _shards(self) -> list[list[int]]:
        """The windows' units (row groups) grouped by shard, in order: what is shuffled
        and shared among workers, so that the order does not depend on how a shard's
        records are grouped into row groups."""
        shards: dict[str, list[int]] = {}
        for u, unit in enumerate(self.windows.units):
            shards.setdefault(unit.fragment.path, []).append(u)
        return list(shards.values())

    @staticmethod
    def _items(records: Iterator[RecordWindows]):
        for rec in records:
            rate = torch.tensor(rec.window_fs, dtype=torch.float64)
            label, index = torch.tensor(rec.label), torch.tensor(rec.index)
            for window in rec.windows:
                yield torch.from_numpy(window), rate, label, index


def array_loader(X: np.ndarray, window_fs: np.ndarray | float, y: np.ndarray,
                 batch_size: int = 64, shuffle: bool = False) -> DataLoader:
    """Batches (x, window_fs, y) of in-memory windows X (n, c, length) at their rates
    (n,) or one rate (Hz), with labels y (n,). Shuffling draws from torch's global
    generator, which cnn.train_cnn seeds."""
    X = np.asarray(X, dtype=np.float32)
    rates = np.broadcast_to(np.asarray(window_fs, dtype=np.float64), (len(X),))
    dataset = TensorDataset(torch.as_tensor(X), torch.as_tensor(rates.copy()),
                            torch.as_tensor(np.asarray(y, dtype=np.int64)))
    return DataLoader(dataset, batch_size=batch_size, shuffle=shuffle)
