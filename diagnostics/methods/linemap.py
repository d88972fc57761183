"""What every method that reads line maps shares (``representation = "linemap"``): its
parameters and window, the rows of its windows (each bearing of the machine on each
channel, diagnostics.representations.bearingwise), their training labels, and the
verdict of each window from its rows' class probabilities. The feature baselines and the
line-map network (:mod:`.linemap_cnn`) mix it in."""
from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from datagen.dataset import CLASSES, DatasetInfo
from datagen.validation import Field

from ..representations.bearingwise import (Rows, block_rows, concatenate, detectable, row_labels,
                                           verdicts)
from ..representations.windows import BLOCK_SAMPLES, WindowSpec
from .base import SEATS, shortest_record

# What a training does with a fault that adds less than detectable_db to its record
# at its noise level: keep it, leave it out, or call it normal (below detection).
DETECTABILITY = ("keep", "exclude", "normal")
# A line map's window: one second at this rate (order-tracked where a record has a
# tachometer), or the shortest train or val record if shorter.
LINEMAP_FS = 25600.0
LINEMAP_SAMPLES = 25600
LINEMAP = "linemap"
# The truth a line-map training reads: which bearing is at fault, and how much its
# fault adds to the record at its noise level.
LINEMAP_LABELS = ("fault_location", "fault_contribution_db", "snr_db")


def linemap_params(representations: tuple[str, ...], default: str) -> dict[str, Field]:
    """The parameters of a method that may read line maps: its representation (one of
    ``representations``, ``linemap`` among them), and the training's treatment of
    faults below detection (DETECTABILITY_PARAMS)."""
    return {"representation": Field(str, choices=representations, default=default,
                                    doc="what the method reads of a window"),
            **DETECTABILITY_PARAMS}


# A line-map training's treatment of the faults it may not hear (every line-map method's).
DETECTABILITY_PARAMS = {
    "detectability": Field(str, choices=DETECTABILITY, default="keep",
                           doc="a line-map training's faults below detectable_db"),
    "detectable_db": Field(float, -200.0, 200.0, default=-10.0,
                           doc="how much a fault adds to its noisy record (dB) to count as "
                               "detectable")}


class LineMaps:
    """Mixed into a Method with linemap_params among its PARAMS."""

    representation: str
    detectability: str
    detectable_db: float

    @property
    def linemap(self) -> bool:
        return self.representation == LINEMAP

    @property
    def ANY_CHANNELS(self) -> bool:       # a line map reads every channel alike
        return self.linemap or super().ANY_CHANNELS

    @property
    def PARALLEL(self) -> bool:           # line maps are computed in worker processes
        return self.linemap or super().PARALLEL

    def fit_labels(self) -> tuple[str, ...]:
        return LINEMAP_LABELS if self.linemap else super().fit_labels()

    def linemap_window(self, dataset: DatasetInfo) -> WindowSpec:
        """The window a line map reads: both seats' vertical channels where the dataset
        has them, a second at LINEMAP_FS, order-tracked, unless the spec says else."""
        if self.window.channels is None:
            seats = tuple(c for c in SEATS if c in dataset.channels)
            self.window = self.window.replace(channels=seats or None)
        if self.window.target_fs is None and self.window.samples_per_rev is None:
            self.window = self.window.replace(target_fs=LINEMAP_FS, track=True)
        if self.window.normalization != "none":
            self.window = self.window.replace(normalization="none")
        self.window.require_channels(dataset)
        window = self.window.for_dataset(dataset, partial=True)
        length = LINEMAP_SAMPLES if window.length == WindowSpec().length else window.length
        self.window = window.replace(length=min(length, shortest_record(dataset, window)))
        return self.window

    def _block_rows(self, X: np.ndarray, meta) -> tuple[Rows, int]:
        return block_rows(X, meta), len(X)

    def rows(self, X, meta, block_samples: int | None = BLOCK_SAMPLES) -> Rows:
        """The line-map rows of every window of X, blocks in worker processes."""
        parts = self.map_blocks("_block_rows", X, meta, block_samples)
        offsets = np.cumsum([0] + [n for _, n in parts[:-1]]).tolist()
        return concatenate([rows for rows, _ in parts], offsets)

    def training_rows(self, X, y, meta) -> tuple[Rows, np.ndarray, np.ndarray]:
        """The rows of training windows, their labels and which the training keeps."""
        rows = self.rows(X, meta)
        labels = row_labels(rows, np.asarray(y), meta["fault_location"].to_numpy())
        keep, labels = detectable(rows, labels, meta, self.detectability, self.detectable_db)
        return rows, labels, keep

    def rows_summary(self, y, keep: np.ndarray) -> dict[str, Any]:
        return {"train_windows": int(len(y)), "train_rows": int(keep.sum()),
                "rows_left_out": int((~keep).sum())}

    @staticmethod
    def verdicts(rows: Rows, probabilities: np.ndarray, n_windows: int
                 ) -> tuple[np.ndarray, pd.DataFrame]:
        """Class scores and per-window columns from the rows' probabilities
        (bearingwise.verdicts); probabilities (rows, len(CLASSES))."""
        assert probabilities.shape[1:] == (len(CLASSES),)
        return verdicts(rows, probabilities, n_windows)
