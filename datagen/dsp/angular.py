"""Order tracking from a tachometer: signals resampled at equal steps of shaft angle.

A tachometer gives the shaft's speed at every sample (Hz); its running integral is
the shaft angle in revolutions, monotone where the speed is positive. Sampling a
signal at ``samples_per_rev`` equal steps of that angle turns lines that move with
the speed (orders) into lines that stay put: in the spectrum of the result, in
cycles per revolution, an order k sits at k whatever the speed did.

The signal is read between its samples by a cubic spline. Nothing is filtered: where
samples_per_rev x speed falls below fs, what lies above samples_per_rev / 2 orders
aliases, so low-pass the signal first (or take its envelope) when that matters.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from .errors import SignalError, as_signals


def shaft_revolutions(speed_hz, fs: float) -> np.ndarray:
    """The shaft angle (revolutions, 0 at the first sample) of a speed trace (n,) in Hz
    sampled at fs, by the trapezoidal rule."""
    speed = as_signals(speed_hz, fs)
    if speed.ndim != 1:
        raise SignalError(f"speed trace of shape {speed.shape}: expected a 1-D array")
    if speed.min() <= 0:
        raise SignalError(f"speed trace down to {speed.min():g} Hz: order tracking needs a "
                          "positive speed throughout")
    return np.concatenate([[0.0], np.cumsum((speed[1:] + speed[:-1]) / 2)]) / fs


def order_track(x, fs: float, speed_hz, samples_per_rev: float, axis: int = -1) -> np.ndarray:
    """Signals ``x`` (..., n) sampled at fs (Hz) along ``axis``, resampled at
    ``samples_per_rev`` samples per revolution of the shaft whose speed trace
    ``speed_hz`` (n,) in Hz the tachometer gave at the same samples.

    Returns (..., m) along ``axis``: m = floor(revolutions x samples_per_rev) + 1
    samples, the first at the first sample's angle. Its spectrum, taken with a rate of
    samples_per_rev, is in orders (cycles per revolution).
    """
    x = as_signals(x, fs, axis=axis)
    revs = shaft_revolutions(speed_hz, fs)
    if revs.shape[-1] != x.shape[-1]:
        raise SignalError(f"speed trace of {revs.shape[-1]} samples for signals of "
                          f"{x.shape[-1]}: expected one speed per sample")
    if not (np.isfinite(samples_per_rev) and samples_per_rev > 0):
        raise SignalError(f"samples_per_rev={samples_per_rev!r}: expected a positive number")
    grid = np.arange(int(np.floor(revs[-1] * samples_per_rev)) + 1) / samples_per_rev
    times = np.interp(grid, revs, np.arange(x.shape[-1]) / fs)
    out = CubicSpline(np.arange(x.shape[-1]) / fs, x, axis=-1)(times)
    return np.moveaxis(out, -1, axis)
