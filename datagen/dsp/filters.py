"""Zero-phase Butterworth filters along an axis."""
from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy import signal

from .errors import as_signals, check_band


@lru_cache(maxsize=256)
def _butter_sos(order: int, low_hz: float, high_hz: float, fs: float) -> np.ndarray:
    """Second-order sections of a Butterworth band-, high- or low-pass (an edge at 0 or
    fs/2 leaves that side open), designed once per band and rate (callers must not
    change them: scipy's filter takes a writable array)."""
    nyquist = fs / 2
    if low_hz <= 0:
        sos = signal.butter(order, high_hz, "lowpass", fs=fs, output="sos")
    elif high_hz >= nyquist:
        sos = signal.butter(order, low_hz, "highpass", fs=fs, output="sos")
    else:
        sos = signal.butter(order, [low_hz, high_hz], "bandpass", fs=fs, output="sos")
    return sos


def bandpass(x, fs: float, low_hz: float, high_hz: float, order: int = 4,
             axis: int = -1) -> np.ndarray:
    """Zero-phase Butterworth band-pass of ``x`` (..., n) to [low_hz, high_hz] along
    ``axis``; same shape out (float64).

    Parameters
    ----------
    x : array of samples, any leading shape.
    fs : sampling rate (Hz).
    low_hz, high_hz : band edges (Hz), 0 <= low < high <= fs/2; an edge at 0 or fs/2
        makes it a high- or low-pass, the full band returns a copy.
    order : Butterworth order per pass (``sosfiltfilt`` runs it twice).
    """
    x = as_signals(x, fs, axis=axis)
    low_hz, high_hz = check_band(fs, low_hz, high_hz)
    if low_hz <= 0 and high_hz >= fs / 2:
        out = x.copy()
    else:
        out = signal.sosfiltfilt(_butter_sos(order, low_hz, high_hz, float(fs)), x, axis=-1)
    return np.moveaxis(out, -1, axis)
