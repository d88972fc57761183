"""Spectra along an axis: the amplitude spectrum and the squared-envelope spectrum."""
from __future__ import annotations

import numpy as np
from scipy import signal

from .errors import as_signals
from .filters import bandpass


def amplitude_spectrum(x, fs: float, axis: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of ``x`` (..., n) sampled at ``fs`` Hz, mean
    removed, Hann window.

    Scaling 2 |X| / sum(window): a component A cos(2 pi f t) at a bin centre reads A.

    Returns
    -------
    freqs_hz : (n // 2 + 1,), spaced fs / n.
    amplitude : (..., n // 2 + 1) along ``axis``, in x's unit.
    """
    x = as_signals(x, fs, axis=axis)
    n = x.shape[-1]
    window = signal.get_window("hann", n)
    spec = 2.0 * np.abs(np.fft.rfft((x - x.mean(axis=-1, keepdims=True)) * window,
                                    axis=-1)) / window.sum()
    return np.fft.rfftfreq(n, 1.0 / fs), np.moveaxis(spec, -1, axis)


def squared_envelope(x, fs: float, band: tuple[float, float] | None = None,
                     axis: int = -1) -> np.ndarray:
    """Squared magnitude of the analytic signal of ``x`` (..., n) along ``axis``,
    band-passed first to ``band`` (low_hz, high_hz) when given; same shape out."""
    x = as_signals(x, fs, axis=axis)
    if band is not None:
        x = bandpass(x, fs, *band)
    env = np.abs(signal.hilbert(x - x.mean(axis=-1, keepdims=True), axis=-1)) ** 2
    return np.moveaxis(env, -1, axis)


def envelope_spectrum(x, fs: float, band: tuple[float, float] | None = None,
                      axis: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """:func:`amplitude_spectrum` of the :func:`squared_envelope` of ``x`` (..., n):
    (freqs_hz (n // 2 + 1,), amplitudes (..., n // 2 + 1) in x's unit squared)."""
    return amplitude_spectrum(squared_envelope(x, fs, band, axis=axis), fs, axis=axis)
