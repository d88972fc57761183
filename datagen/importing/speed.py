"""A shaft's speed at every sample, from a tachometer's pulses or a speed profile.

Functions of 1-D arrays; speeds in Hz, rates in Hz, times in s.
"""
from __future__ import annotations

import numpy as np

# The Schmitt trigger's thresholds, as fractions of the pulse train's range.
LOW_LEVEL, HIGH_LEVEL = 0.4, 0.6


def pulse_times_s(pulses: np.ndarray, fs: float) -> np.ndarray:
    """Times (s) of the rising edges of a pulse train (n,): where it crosses the middle
    of its range going up, after it has been below 40 % of the range (a Schmitt
    trigger, so that noise on a level makes no edge), refined by linear interpolation
    between the two samples around the 50 % level."""
    x = np.asarray(pulses, dtype=np.float64)
    low, high = float(x.min()), float(x.max())
    if high <= low:
        return np.zeros(0)
    span = high - low
    state = np.full(x.size, -1, dtype=np.int64)          # -1 unknown, 0 low, 1 high
    state[x < low + LOW_LEVEL * span] = 0
    state[x > low + HIGH_LEVEL * span] = 1
    known = np.where(state >= 0, np.arange(x.size), 0)
    held = state[np.maximum.accumulate(known)]            # the last known level
    held[: np.argmax(state >= 0)] = -1
    rises = np.flatnonzero((held[1:] == 1) & (held[:-1] == 0)) + 1
    middle = low + 0.5 * span
    ups = np.flatnonzero((x[:-1] < middle) & (x[1:] >= middle))   # x[i] < middle <= x[i+1]
    start = ups[np.searchsorted(ups, rises, side="right") - 1]     # the last one before each
    a, b = x[start], x[start + 1]
    return (start + (middle - a) / (b - a)) / fs


def tacho_speed_hz(pulses: np.ndarray, fs: float, pulses_per_rev: int = 1) -> np.ndarray:
    """The shaft speed (Hz) at every sample (n,) from a tachometer's pulse train:
    1 / (pulses_per_rev x the time between two rising edges), placed midway between
    them and interpolated linearly (held constant before the first and after the
    last). ValueError when the train holds fewer than three edges."""
    times = pulse_times_s(pulses, fs)
    if times.size < 3:
        raise ValueError(f"{times.size} pulse(s) found, expected 3 or more")
    gaps = np.diff(times)
    t = np.arange(len(pulses)) / fs
    return np.interp(t, (times[1:] + times[:-1]) / 2, 1.0 / (pulses_per_rev * gaps))


def profile_speed_hz(points: tuple[tuple[float, float], ...], n: int, fs: float) -> np.ndarray:
    """The speed (Hz) at every sample (n,) of a profile of (time_s, speed_hz) points,
    interpolated linearly, held constant outside them."""
    times, speeds = np.array(points, dtype=np.float64).T
    return np.interp(np.arange(n) / fs, times, speeds)
