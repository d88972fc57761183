"""Localized defects as kinematic windows (MODEL.md §4); the kinds that make them
are in :mod:`datagen.faults`.

A defect is described by *windows*: a ball j of the faulted bearing releases its
contact by ``depth_m`` while the angle ``rate * t + offset`` lies within
``(-half_width, half_width)`` modulo 2 pi. Every window's angle is linear in t,
so its entry and exit times are known in closed form: the integrator splits its
steps there and keeps its order through the jumps (MODEL.md §8).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

TWO_PI = 2 * math.pi


@dataclass(frozen=True)
class Windows:
    """Defect windows of one bearing, each (n_windows,): ball index, angular rate
    (rad/s), angle offset at t = 0 (rad), half width (rad); ``depth_m`` is the
    release delta_Dmax (m), the same for every window."""

    ball: np.ndarray
    rate: np.ndarray
    offset: np.ndarray
    half_width: np.ndarray
    depth_m: float

    @classmethod
    def empty(cls) -> "Windows":
        z = np.zeros(0)
        return cls(np.zeros(0, dtype=np.int64), z, z, z, 0.0)


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angle wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, TWO_PI)


def active_at(windows: Windows, t: float) -> np.ndarray:
    """Boolean (n_windows,): which windows are open at time t (s)."""
    return np.abs(wrap(windows.rate * t + windows.offset)) < windows.half_width


def open_at_start(windows: Windows, events: tuple[np.ndarray, np.ndarray, np.ndarray]
                  ) -> np.ndarray:
    """Boolean (n_windows,): which windows are open at t = 0, consistent with ``events``.

    A window whose first event closes it was open; one whose first event opens it was
    closed. Only windows with no event take the angle at t = 0, so that rounding on an
    edge can never leave a window closing before it opened.
    """
    is_open = active_at(windows, 0.0)
    _, index, state = events
    windows_hit, first = np.unique(index, return_index=True)
    is_open[windows_hit] = state[first] == 0
    return is_open


def window_events(windows: Windows, t_end: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All entries and exits in (0, t_end], sorted by time.

    Returns times (s), window indices and the new state (1 open, 0 closed), each (n_events,).
    """
    times, index, state = [], [], []
    for w in range(len(windows.rate)):
        rate = windows.rate[w]
        if rate == 0.0:
            continue
        for edge, opens in ((-windows.half_width[w], rate > 0), (windows.half_width[w], rate < 0)):
            # rate * t + offset = edge + 2 pi n, for t in (0, t_end]
            n_a = (windows.offset[w] - edge) / TWO_PI
            n_b = (rate * t_end + windows.offset[w] - edge) / TWO_PI
            n_lo, n_hi = math.floor(min(n_a, n_b)), math.ceil(max(n_a, n_b))
            n = np.arange(n_lo, n_hi + 1)
            t = (edge + TWO_PI * n - windows.offset[w]) / rate
            t = t[(t > 0.0) & (t <= t_end)]
            times.append(t)
            index.append(np.full(len(t), w, dtype=np.int64))
            state.append(np.full(len(t), 1 if opens else 0, dtype=np.int64))
    if not times:
        return np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    times = np.concatenate(times)
    order = np.argsort(times, kind="stable")
    return times[order], np.concatenate(index)[order], np.concatenate(state)[order]
