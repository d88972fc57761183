"""Spectra of sampled signals: the amplitude spectrum and the squared-envelope
spectrum, shared by the simulator's plots and the diagnostics."""
from __future__ import annotations

import numpy as np
from scipy import signal


def amplitude_spectrum(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of x (n,) sampled at fs (Hz), mean removed, Hann window.

    Scaling 2 |X| / sum(window): a component A cos(2 pi f t) at a bin centre reads A.
    Returns (freqs_hz (n//2 + 1,) spaced fs / n, amplitude in x's unit).
    """
    x = np.asarray(x, dtype=float)
    window = signal.get_window("hann", len(x))
    spec = 2.0 * np.abs(np.fft.rfft((x - x.mean()) * window)) / window.sum()
    return np.fft.rfftfreq(len(x), 1.0 / fs), spec


def bandpass(x: np.ndarray, fs: float, low_hz: float, high_hz: float, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth band-pass of x (..., n) to [low_hz, high_hz] along the
    last axis; same shape out.

    ``order`` per pass (sosfiltfilt doubles it); an edge at 0 or fs/2 makes it a
    high- or low-pass, the full band returns a copy.
    """
    x = np.asarray(x, dtype=float)
    nyquist = fs / 2
    if not 0 <= low_hz < high_hz <= nyquist:
        raise ValueError(f"band [{low_hz:g}, {high_hz:g}] Hz: expected 0 <= low < high <= "
                         f"fs/2 = {nyquist:g}")
    if low_hz <= 0 and high_hz >= nyquist:
        return x.copy()
    if low_hz <= 0:
        sos = signal.butter(order, high_hz, "lowpass", fs=fs, output="sos")
    elif high_hz >= nyquist:
        sos = signal.butter(order, low_hz, "highpass", fs=fs, output="sos")
    else:
        sos = signal.butter(order, [low_hz, high_hz], "bandpass", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, x)


def squared_envelope(x: np.ndarray, fs: float, band: tuple[float, float] | None = None) -> np.ndarray:
    """Squared magnitude of the analytic signal of x (n,), band-passed first when ``band`` (Hz)."""
    x = np.asarray(x, dtype=float)
    if band is not None:
        x = bandpass(x, fs, *band)
    return np.abs(signal.hilbert(x - x.mean())) ** 2


def envelope_spectrum(x: np.ndarray, fs: float, band: tuple[float, float] | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude spectrum of the squared envelope of x (mean removed).

    Returns (freqs_hz, amplitude in x's unit squared).
    """
    return amplitude_spectrum(squared_envelope(x, fs, band), fs)
