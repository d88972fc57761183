"""Decisions per bearing: a window is judged bearing by bearing of its machine, each on
its own line map (:mod:`.linemaps`), and the machine's verdict is its worst bearing,
which the output names.

A window of c channels on a machine of b distinct bearings (positions that share their
lines count as one, :mod:`.lines`) gives c x b rows, each one line map; a row's
label, for training, is the window's fault class where the bearing is the faulted one
and normal elsewhere. A row's fault score is 1 - its probability of normal; a bearing
scores its channels' largest; the machine, its bearings' largest.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from datagen.dataset import CLASSES

from .linemaps import SHAPE, window_maps
from .lines import lines_of

NORMAL = CLASSES.index("normal")
CENTRAL = 5         # the offsets nearest a line (of linemaps.OFFSETS): within +-2 %
LOCATED_AT = "located_at"


@dataclass(frozen=True)
class Rows:
    """The line maps of a block of windows, one row per (window, channel, bearing):
    maps (rows, *SHAPE) in dB; window (rows,) the window's position in the block;
    positions (rows,) the bearing's positions joined by '|'."""

    maps: np.ndarray
    window: np.ndarray
    positions: np.ndarray

    @property
    def features(self) -> np.ndarray:
        """(rows, 3 x bands x lines) what a feature model reads of each map: per band and
        line, the strongest offset, the strongest of the CENTRAL offsets around the line
        and the median over the offsets (the line's background)."""
        centre = self.maps.shape[-1] // 2
        near = self.maps[..., centre - CENTRAL // 2:centre + CENTRAL // 2 + 1]
        summary = (self.maps.max(axis=-1), near.max(axis=-1), np.median(self.maps, axis=-1))
        return np.concatenate(summary, axis=-1).reshape(len(self.maps), -1)


def block_rows(X: np.ndarray, meta: pd.DataFrame) -> Rows:
    """The rows of windows X (k, c, length) with their meta rows (window_fs, the
    machine's bearings and speed)."""
    maps, window, positions = [], [], []
    for i, (x, row) in enumerate(zip(X, meta.to_dict("records"))):
        bearings = lines_of(row)
        found = window_maps(x, row["window_fs"], bearings)        # (c, b, *SHAPE)
        maps.append(found.reshape(-1, *SHAPE).astype(np.float32))
        window += [i] * (found.shape[0] * found.shape[1])
        positions += ["|".join(b.positions) for b in bearings] * found.shape[0]
    if not maps:
        return Rows(np.zeros((0, *SHAPE)), np.zeros(0, np.int64), np.zeros(0, object))
    return Rows(np.concatenate(maps), np.asarray(window), np.asarray(positions, dtype=object))


def concatenate(parts: list[Rows], offsets: list[int]) -> Rows:
    """Rows of several blocks, their windows renumbered by each block's first window."""
    return Rows(np.concatenate([p.maps for p in parts]),
                np.concatenate([p.window + o for p, o in zip(parts, offsets)]),
                np.concatenate([p.positions for p in parts]))


def row_labels(rows: Rows, y: np.ndarray, fault_location: np.ndarray) -> np.ndarray:
    """(rows,) each row's class: its window's where its bearing is the faulted one
    (fault_location among its positions), normal elsewhere and on healthy windows."""
    here = np.array([str(loc) in pos.split("|") for loc, pos in
                     zip(fault_location[rows.window], rows.positions)], dtype=bool)
    return np.where(here, y[rows.window], NORMAL).astype(np.int64)


def detectable(rows: Rows, labels: np.ndarray, meta: pd.DataFrame, mode: str,
               threshold_db: float) -> tuple[np.ndarray, np.ndarray]:
    """What a training keeps of its rows, and their labels, given how much each fault
    adds to its record at its noise level: meta's fault_contribution_db (NaN where the
    dataset does not say: kept) less the noise's share, 10 log10(1 + 10^(-snr/10)).
    A faulty row below threshold_db is kept (``keep``), left out (``exclude``) or
    labelled normal (``normal``). Returns (keep (rows,) bool, labels (rows,))."""
    keep = np.ones(len(labels), dtype=bool)
    if mode == "keep" or "fault_contribution_db" not in meta:
        return keep, labels
    contribution = meta["fault_contribution_db"].to_numpy(dtype=float)
    snr = meta["snr_db"].to_numpy(dtype=float) if "snr_db" in meta else np.full(len(meta), np.inf)
    noise_db = 10 * np.log10(1 + 10 ** (-np.minimum(snr, 300.0) / 10))
    weak = (contribution - noise_db < threshold_db)[rows.window] & (labels != NORMAL)
    if mode == "exclude":
        return ~weak, labels
    return keep, np.where(weak, NORMAL, labels)


def verdicts(rows: Rows, probabilities: np.ndarray, n_windows: int
             ) -> tuple[np.ndarray, pd.DataFrame]:
    """Class scores (n_windows, len(CLASSES)) and per-window columns from the rows'
    class probabilities (rows, len(CLASSES)): a window's worst row (highest fault
    score) gives its scores, its ``faulty_score`` and where it is (``located_at``: that
    bearing's positions). A window without a row scores as healthy."""
    fault = 1.0 - probabilities[:, NORMAL]
    scores = np.zeros((n_windows, len(CLASSES)))
    scores[:, NORMAL] = 1.0
    located = np.full(n_windows, "", dtype=object)
    best = np.full(n_windows, -np.inf)
    for r in np.argsort(fault, kind="stable"):          # the worst last: it stays
        w = rows.window[r]
        if fault[r] >= best[w]:
            best[w] = fault[r]
            scores[w] = probabilities[r]
            located[w] = rows.positions[r]
    best = np.where(np.isfinite(best), best, 0.0)
    return scores, pd.DataFrame({"faulty_score": best, LOCATED_AT: located})
