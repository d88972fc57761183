"""Resampling along an axis: to another rate (polyphase), and order tracking at a
constant shaft speed (a rate that puts a fixed number of samples in a revolution)."""
from __future__ import annotations

from fractions import Fraction
import math

import numpy as np
from scipy.signal import resample_poly

from .errors import SignalError

MAX_RESAMPLE_DENOMINATOR = 10_000
ORDER_DENOMINATOR = 1000
ORDER_RATE_TOLERANCE = 1e-3


def resample_ratio(fs: float, target_fs: float) -> Fraction:
    """target_fs / fs as a fraction up / down with down <= MAX_RESAMPLE_DENOMINATOR
    (exact to 1e-9), or SignalError."""
    ratio = target_fs / fs
    frac = Fraction(ratio).limit_denominator(MAX_RESAMPLE_DENOMINATOR)
    if frac == 0 or abs(float(frac) - ratio) > 1e-9 * ratio:
        raise SignalError(f"cannot resample {fs:g} Hz to {target_fs:g} Hz: the ratio is not a "
                          f"fraction with a denominator <= {MAX_RESAMPLE_DENOMINATOR}")
    return frac


def resample(x: np.ndarray, fs: float, target_fs: float, axis: int = -1) -> np.ndarray:
    """Resample ``x`` (..., n) at ``fs`` Hz to ``target_fs`` Hz along ``axis``
    (polyphase, scipy.signal.resample_poly); the length becomes ceil(n * up / down),
    :func:`resampled_length`. The same rate returns ``x`` itself."""
    if fs == target_fs:
        return x
    frac = resample_ratio(fs, target_fs)
    return resample_poly(x, frac.numerator, frac.denominator, axis=axis)


def resampled_length(n_samples: int, fs: float, target_fs: float) -> int:
    """Samples of a record of n_samples at fs Hz once :func:`resample`d to target_fs."""
    if fs == target_fs:
        return int(n_samples)
    frac = resample_ratio(fs, target_fs)
    return -(-int(n_samples) * frac.numerator // frac.denominator)


def order_rate(fs: float, speed_hz: float, samples_per_rev: float) -> float:
    """The rate (Hz) that puts ``samples_per_rev`` samples in one revolution of a shaft
    at ``speed_hz`` (a record at ``fs`` Hz resampled to it is order-tracked): fs times
    the nearest fraction with a denominator <= ORDER_DENOMINATOR, which must lie within
    ORDER_RATE_TOLERANCE (relative) of samples_per_rev x speed_hz (typically within
    1e-5); SignalError otherwise."""
    if not (math.isfinite(speed_hz) and speed_hz > 0):
        raise SignalError(f"speed {speed_hz!r} Hz: order tracking needs a positive shaft speed")
    wanted = samples_per_rev * speed_hz
    frac = Fraction(wanted / fs).limit_denominator(ORDER_DENOMINATOR)
    rate = fs * frac.numerator / frac.denominator
    if frac == 0 or abs(rate / wanted - 1) > ORDER_RATE_TOLERANCE:
        raise SignalError(f"cannot order-track {fs:g} Hz to {samples_per_rev:g} samples per "
                          f"revolution at {speed_hz:g} Hz: {wanted:g} Hz is too far below fs")
    return rate
