"""Signal processing shared by the simulator's plots and the diagnostics, in the
style of :mod:`scipy.signal`: plain functions of arrays of shape (..., n) with a
sampling rate ``fs`` (Hz) and an ``axis``, vectorized over the leading axes.

It imports nothing of ``datagen``'s other modules nor of ``diagnostics``.
"""
from .errors import SignalError, as_signal, as_signals, check_band, check_rate
from .filters import bandpass
from .kurtogram import (MIN_SIGNAL_SAMPLES, Kurtogram, default_levels, demodulation_band,
                        fast_kurtogram)
from .resampling import order_rate, resample, resample_ratio, resampled_length
from .spectra import amplitude_spectrum, envelope_spectrum, squared_envelope

__all__ = ["Kurtogram", "MIN_SIGNAL_SAMPLES", "SignalError", "amplitude_spectrum", "as_signal",
           "as_signals", "bandpass", "check_band", "check_rate", "default_levels",
           "demodulation_band", "envelope_spectrum", "fast_kurtogram", "order_rate",
           "resample", "resample_ratio", "resampled_length", "squared_envelope"]
