"""Spectra of sampled signals: the amplitude spectrum and the squared-envelope
spectrum, shared by the simulator's plots and the diagnostics."""
from __future__ import annotations

import numpy as np
from scipy import signal


def amplitude_spectrum(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of x (n,) sampled at fs (Hz), Hann window.

    Returns (freqs_hz (n//2 + 1,), amplitude in x's unit): a sine of amplitude A
    at a bin centre reads A.
    """
    x = np.asarray(x, dtype=float)
    window = np.hanning(len(x))
    spec = np.abs(np.fft.rfft((x - x.mean()) * window)) * 2.0 / window.sum()
    return np.fft.rfftfreq(len(x), 1.0 / fs), spec


def bandpass(x: np.ndarray, fs: float, low_hz: float, high_hz: float, order: int = 6) -> np.ndarray:
    """Zero-phase Butterworth band-pass of x (n,) between low_hz and high_hz."""
    nyquist = fs / 2
    low = max(low_hz, 1e-3 * nyquist) / nyquist
    high = min(high_hz, 0.999 * nyquist) / nyquist
    if not 0 < low < high < 1:
        raise ValueError(f"band [{low_hz:g}, {high_hz:g}] Hz does not fit below fs/2 = {nyquist:g} Hz")
    sos = signal.butter(order, [low, high], btype="bandpass", output="sos")
    return signal.sosfiltfilt(sos, np.asarray(x, dtype=float))


def squared_envelope(x: np.ndarray, fs: float, band: tuple[float, float] | None = None) -> np.ndarray:
    """Squared magnitude of the analytic signal of x, band-passed first when ``band`` (Hz)."""
    if band is not None:
        x = bandpass(x, fs, *band)
    return np.abs(signal.hilbert(np.asarray(x, dtype=float) - np.mean(x))) ** 2


def envelope_spectrum(x: np.ndarray, fs: float, band: tuple[float, float] | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude spectrum of the squared envelope of x (mean removed).

    Returns (freqs_hz, amplitude in x's unit squared).
    """
    return amplitude_spectrum(squared_envelope(x, fs, band), fs)
