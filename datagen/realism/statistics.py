"""The per-window statistics of the realism report: what a bearing's vibration looks
like to envelope analysis and to the features, level-free, on windows of one rate.

:func:`window_statistics` computes them on a stack of windows (w, n), every window
with its own bearing lines and its own usable band; :data:`STATISTICS` names them in
order and :data:`DESCRIPTIONS` says what each is.

Every window is mean-removed first. With f_r the speed of the bearing's inner ring
and BPFI, BPFO, BSF, FTF its lines in Hz (at the window's speed):

=============================  ===========================================================
statistic                      definition
=============================  ===========================================================
``<line>_db@<band>``           prominence (dB) of an envelope line: in the squared
                               envelope spectrum (SES, :func:`datagen.dsp.squared_envelope`
                               then :func:`datagen.dsp.amplitude_spectrum`) of the window
                               band-passed to ``<band>``, 20 log10 of the largest bin
                               within f +- max(1.5 % f, 1 bin) over the median of the bins
                               within f +- max(15 % f, 6 bins) less those (and less bin 0).
                               NaN where that neighbourhood passes the SES's support (the
                               band's width) or the window's Nyquist, where fewer than 4
                               bins are left for the median, or where the band lies above
                               the window's Nyquist. Lines (``<line>``): ``shaft_1x``,
                               ``shaft_2x``, ``shaft_3x`` (f_r, 2 f_r, 3 f_r), ``bpfi``,
                               ``bpfi_2x``, ``bpfi_3x``, ``bpfi_minus_shaft``,
                               ``bpfi_plus_shaft`` (BPFI -+ f_r), ``bpfo``, ``bpfo_2x``,
                               ``bsf_2x``, ``bsf_4x``, ``ftf``. Bands (``<band>``):
                               ``kurtogram``, the window's :func:`datagen.dsp.demodulation_band`
                               for max(3 (BPFI + f_r), 1.15 x the highest line), the
                               detector's band widened so that every line's neighbourhood
                               fits; and the fixed ``0.5-1.5kHz``, ``1.5-3kHz``, ``3-5.5kHz``.
``kurtosis``                   excess kurtosis, m4 / m2^2 - 3, of the window high-passed at
                               10 Hz (:func:`datagen.dsp.bandpass` over the window mirrored
                               by 0.3 s at each end, so that its edges do not ring).
``crest_factor_db``            20 log10(max |x| / RMS) of the same high-passed window.
``kurtogram_max``              the largest spectral kurtosis of the window's fast kurtogram
                               (:func:`datagen.dsp.fast_kurtogram`, every band competing).
``kurtogram_centre_hz``        the centre of that band (Hz).
``kurtogram_bandwidth_hz``     its width (Hz).
``envelope_floor_db``          20 log10 of the ``bpfi_db@kurtogram`` background (the median
                               above) over the mean of the squared envelope in the same
                               band: the envelope's floor near BPFI, whatever the level.
``octave_<a>-<b>Hz_db``        10 log10 of the share of the window's power (Hann-windowed
                               spectrum) in [a, b) Hz, re its total, for the octaves
                               62.5-125 ... 2000-4000 Hz and 4000-6000 Hz; NaN where b lies
                               above the window's Nyquist.
=============================  ===========================================================

A window's Nyquist is half the lower of its record's rate and the windows' rate: a
record resampled up holds nothing above its own.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd

from ..dsp import (amplitude_spectrum, bandpass, demodulation_band, fast_kurtogram,
                   squared_envelope)

# The bases every line is made of, the columns of ``bearing_hz``.
BASES = ("shaft", "bpfi", "bpfo", "bsf", "ftf")
# Each envelope line as its coefficients on BASES.
LINES: dict[str, tuple[float, ...]] = {
    "shaft_1x": (1, 0, 0, 0, 0), "shaft_2x": (2, 0, 0, 0, 0), "shaft_3x": (3, 0, 0, 0, 0),
    "bpfi": (0, 1, 0, 0, 0), "bpfi_2x": (0, 2, 0, 0, 0), "bpfi_3x": (0, 3, 0, 0, 0),
    "bpfi_minus_shaft": (-1, 1, 0, 0, 0), "bpfi_plus_shaft": (1, 1, 0, 0, 0),
    "bpfo": (0, 0, 1, 0, 0), "bpfo_2x": (0, 0, 2, 0, 0),
    "bsf_2x": (0, 0, 0, 2, 0), "bsf_4x": (0, 0, 0, 4, 0),
    "ftf": (0, 0, 0, 0, 1),
}
KURTOGRAM_BAND = "kurtogram"
FIXED_BANDS_HZ: dict[str, tuple[float, float]] = {
    "0.5-1.5kHz": (500.0, 1500.0), "1.5-3kHz": (1500.0, 3000.0), "3-5.5kHz": (3000.0, 5500.0)}
OCTAVE_EDGES_HZ = (62.5, 125.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0, 6000.0)
HIGHPASS_HZ = 10.0              # the time-domain statistics' high-pass
HIGHPASS_PAD_PERIODS = 3.0      # and the mirror image it is run over at each end
PEAK_SHARE, PEAK_MIN_BINS = 0.015, 1.0          # a line's search window: +- f x share
BACKGROUND_SHARE, BACKGROUND_MIN_BINS = 0.15, 6.0   # and its background's
MIN_BACKGROUND_BINS = 4


def _octave_name(low: float, high: float) -> str:
    return f"octave_{low:g}-{high:g}Hz_db"


OCTAVES = tuple(_octave_name(low, high)
                for low, high in zip(OCTAVE_EDGES_HZ[:-1], OCTAVE_EDGES_HZ[1:]))
PROMINENCES = tuple(f"{line}_db@{band}" for band in (KURTOGRAM_BAND, *FIXED_BANDS_HZ)
                    for line in LINES)
STATISTICS = (*PROMINENCES, "kurtosis", "crest_factor_db", "kurtogram_max",
              "kurtogram_centre_hz", "kurtogram_bandwidth_hz", "envelope_floor_db", *OCTAVES)
# What the table always shows and the figure draws.
KEY_STATISTICS = ("bpfi_db@kurtogram", "bpfo_db@kurtogram", "bsf_2x_db@kurtogram",
                  "shaft_1x_db@kurtogram", "kurtosis", "crest_factor_db", "envelope_floor_db")
_LINE_WORDS = {"shaft_1x": "f_r", "shaft_2x": "2 f_r", "shaft_3x": "3 f_r", "bpfi": "BPFI",
               "bpfi_2x": "2 BPFI", "bpfi_3x": "3 BPFI", "bpfi_minus_shaft": "BPFI - f_r",
               "bpfi_plus_shaft": "BPFI + f_r", "bpfo": "BPFO", "bpfo_2x": "2 BPFO",
               "bsf_2x": "2 BSF", "bsf_4x": "4 BSF", "ftf": "FTF"}
DESCRIPTIONS: dict[str, str] = {
    **{f"{line}_db@{band}": f"prominence of the SES line at {_LINE_WORDS[line]} over its "
                            f"neighbourhood's median, demodulated in the "
                            + ("kurtogram's band" if band == KURTOGRAM_BAND else band) + " (dB)"
       for band in (KURTOGRAM_BAND, *FIXED_BANDS_HZ) for line in LINES},
    "kurtosis": f"excess kurtosis of the window high-passed at {HIGHPASS_HZ:g} Hz",
    "crest_factor_db": f"peak over RMS of the window high-passed at {HIGHPASS_HZ:g} Hz (dB)",
    "kurtogram_max": "largest spectral kurtosis of the fast kurtogram",
    "kurtogram_centre_hz": "centre of the kurtogram's band of largest kurtosis (Hz)",
    "kurtogram_bandwidth_hz": "width of the kurtogram's band of largest kurtosis (Hz)",
    "envelope_floor_db": "median of the SES near BPFI (kurtogram's band) over the squared "
                         "envelope's mean (dB)",
    **{_octave_name(low, high): f"share of the power in {low:g}-{high:g} Hz, re the total (dB)"
       for low, high in zip(OCTAVE_EDGES_HZ[:-1], OCTAVE_EDGES_HZ[1:])},
}


def line_frequencies(bearing_hz: np.ndarray) -> np.ndarray:
    """The envelope lines (w, len(LINES)) in Hz of windows whose bases are
    ``bearing_hz`` (w, len(BASES)) in Hz."""
    return np.asarray(bearing_hz, dtype=float) @ np.array(list(LINES.values()), dtype=float).T


def line_levels(freqs_hz: np.ndarray, spectra: np.ndarray, lines_hz: np.ndarray,
                support_hz) -> tuple[np.ndarray, np.ndarray]:
    """Each line's peak and background in amplitude spectra, as the module's table
    defines them: the largest bin within f +- max(1.5 % f, 1 bin) and the median of
    the bins within f +- max(15 % f, 6 bins) less those and bin 0.

    Parameters
    ----------
    freqs_hz : ndarray of shape (m,)
        The spectra's bins, evenly spaced from 0 (Hz).
    spectra : ndarray of shape (w, m)
        Amplitude spectra, one per window.
    lines_hz : ndarray of shape (w, k)
        The lines looked at in each spectrum (Hz; NaN: none).
    support_hz : float or ndarray of shape (w,)
        The highest frequency each spectrum carries (an SES: its band's width).

    Returns
    -------
    peak, background : ndarray of shape (w, k)
        In the spectra's unit; NaN where a line's neighbourhood passes the support or
        the last bin, or leaves fewer than MIN_BACKGROUND_BINS bins to the median.
    """
    lines_hz = np.asarray(lines_hz, dtype=float)
    w, k = lines_hz.shape
    df = float(freqs_hz[1] - freqs_hz[0])
    support = np.broadcast_to(np.asarray(support_hz, dtype=float), (w,))[:, None]
    reach_hz = np.maximum(BACKGROUND_SHARE * lines_hz, BACKGROUND_MIN_BINS * df)
    usable = np.isfinite(lines_hz) & (lines_hz > 0) & (lines_hz + reach_hz <= support) \
        & (lines_hz + reach_hz <= freqs_hz[-1])
    lines_hz = np.where(usable, lines_hz, 0.0)
    reach_hz = np.where(usable, reach_hz, 0.0)
    peak_hz = np.maximum(PEAK_SHARE * lines_hz, PEAK_MIN_BINS * df)
    # Every line's neighbourhood gathered as the bins centre - K ... centre + K.
    K = int(math.ceil(reach_hz.max() / df)) + 1 if usable.any() else 1
    index = np.rint(lines_hz / df).astype(np.int64)[..., None] + np.arange(-K, K + 1)
    inside = (index >= 1) & (index < len(freqs_hz))
    values = np.take_along_axis(spectra[:, None, :],
                                np.clip(index, 0, len(freqs_hz) - 1).reshape(w, 1, -1),
                                axis=-1).reshape(w, k, -1)
    distance = np.abs(index * df - lines_hz[..., None])
    in_peak = inside & (distance <= peak_hz[..., None])
    in_background = inside & ~in_peak & (distance <= reach_hz[..., None])
    keep = usable & (in_background.sum(axis=-1) >= MIN_BACKGROUND_BINS)
    peak = np.where(in_peak, values, -np.inf).max(axis=-1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)     # the unusable lines' empty sets
        background = np.nanmedian(np.where(in_background, values, np.nan), axis=-1)
    return np.where(keep, peak, np.nan), np.where(keep, background, np.nan)


def level_db(numerator: np.ndarray, denominator: np.ndarray) -> np.ndarray:
    """20 log10(numerator / denominator) of amplitudes, NaN where either is not
    positive or not finite."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.asarray(numerator, dtype=float) / np.asarray(denominator, dtype=float)
        return np.where((ratio > 0) & np.isfinite(ratio), 20 * np.log10(ratio), np.nan)


def _band_levels(x: np.ndarray, fs: float, band: tuple[float, float], lines_hz: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Peaks and backgrounds (w, k) of the lines in the SES of windows x (w, n)
    band-passed to one band, and the squared envelope's mean (w,)."""
    env = squared_envelope(x, fs, band)
    freqs, ses = amplitude_spectrum(env, fs)
    peak, background = line_levels(freqs, ses, lines_hz, band[1] - band[0])
    return peak, background, env.mean(axis=-1)


def demodulation_widths(bearing_hz: np.ndarray, lines_hz: np.ndarray, fs: float) -> np.ndarray:
    """The band width (w,) the kurtogram's band is chosen for (Hz): the detector's 3 x
    (BPFI + f_r) (diagnostics.envelope.detect_bpfi), widened to 1.15 x the highest line
    so that every line's neighbourhood fits, at most fs / 2."""
    shaft, bpfi = bearing_hz[:, BASES.index("shaft")], bearing_hz[:, BASES.index("bpfi")]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)     # a window without a line
        top = np.nanmax(np.where(lines_hz > 0, lines_hz, np.nan), axis=1)
    width = np.fmax(3 * (bpfi + shaft), (1 + BACKGROUND_SHARE) * top)
    return np.minimum(np.nan_to_num(width, nan=fs / 4), fs / 2)


def _kurtogram_band(x: np.ndarray, fs: float, lines_hz: np.ndarray, bearing_hz: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Prominences (w, k) in each window's demodulation band, and the envelope floor
    (w,) there (dB)."""
    lows, highs = demodulation_band(x, fs, demodulation_widths(bearing_hz, lines_hz, fs))
    bands = np.column_stack([np.atleast_1d(lows), np.atleast_1d(highs)])
    prominence = np.full(lines_hz.shape, np.nan)
    floor = np.full(len(x), np.nan)
    for low, high in np.unique(bands, axis=0):
        rows = np.flatnonzero((bands[:, 0] == low) & (bands[:, 1] == high))
        peak, background, mean = _band_levels(x[rows], fs, (float(low), float(high)),
                                              lines_hz[rows])
        prominence[rows] = level_db(peak, background)
        floor[rows] = level_db(background[:, list(LINES).index("bpfi")], mean)
    return prominence, floor


def highpassed(x: np.ndarray, fs: float) -> np.ndarray:
    """Windows x (w, n) high-passed at HIGHPASS_HZ (:func:`datagen.dsp.bandpass`), each
    mirrored at both ends by HIGHPASS_PAD_PERIODS periods of the edge first (at most
    n - 1 samples), so that the filter's start and end do not ring in the window."""
    pad = min(x.shape[-1] - 1, int(HIGHPASS_PAD_PERIODS * fs / HIGHPASS_HZ))
    padded = np.pad(x, ((0, 0), (pad, pad)), mode="reflect")
    return bandpass(padded, fs, HIGHPASS_HZ, fs / 2)[:, pad:pad + x.shape[-1]]


def _time_domain(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Excess kurtosis and crest factor (dB) of windows x (w, n) high-passed."""
    y = highpassed(x, fs)
    y = y - y.mean(axis=-1, keepdims=True)
    m2 = np.mean(y ** 2, axis=-1)
    m4 = np.mean(y ** 4, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        kurtosis = np.where(m2 > 0, m4 / m2 ** 2 - 3.0, np.nan)
    return kurtosis, level_db(np.abs(y).max(axis=-1), np.sqrt(m2))


def _octave_shares(x: np.ndarray, fs: float, nyquist_hz: np.ndarray) -> np.ndarray:
    """Power shares (w, len(OCTAVES)) in dB re the total, NaN above the Nyquist."""
    freqs, amplitude = amplitude_spectrum(x, fs)
    power = amplitude ** 2
    total = power.sum(axis=-1, keepdims=True)
    shares = np.column_stack([power[:, (freqs >= low) & (freqs < high)].sum(axis=-1)
                              for low, high in zip(OCTAVE_EDGES_HZ[:-1], OCTAVE_EDGES_HZ[1:])])
    with np.errstate(divide="ignore", invalid="ignore"):
        db = np.where((shares > 0) & (total > 0), 10 * np.log10(shares / total), np.nan)
    above = np.asarray(OCTAVE_EDGES_HZ[1:])[None, :] > nyquist_hz[:, None]
    return np.where(above, np.nan, db)


def window_statistics(x, fs: float, bearing_hz, nyquist_hz=None) -> pd.DataFrame:
    """The statistics of the module's table for every window of a stack.

    Parameters
    ----------
    x : array_like of shape (w, n)
        Windows of one length at one rate, any unit.
    fs : float
        Their rate (Hz).
    bearing_hz : array_like of shape (w, 5)
        Each window's bearing of interest at its speed, Hz, in BASES order: the inner
        ring's speed f_r, BPFI, BPFO, BSF and FTF.
    nyquist_hz : float or array_like of shape (w,), optional
        The highest frequency each window holds (half its record's rate where that is
        below fs); default fs / 2.

    Returns
    -------
    pandas.DataFrame
        w rows, the columns STATISTICS (float; NaN where a statistic is undefined).

    Examples
    --------
    A 3 kHz resonance struck 80 times a second, the lines of a bearing with f_r = 20 Hz
    and BPFI = 80 Hz:

    >>> import numpy as np
    >>> from datagen.realism.statistics import window_statistics
    >>> fs = 12000.0
    >>> t = np.arange(12000) / fs
    >>> x = np.random.default_rng(0).normal(0.0, 0.05, t.size)
    >>> x += (np.sin(2 * np.pi * 80.0 * t) > 0.95) * np.sin(2 * np.pi * 3000.0 * t)
    >>> stats = window_statistics(x[None], fs, [[20.0, 80.0, 55.0, 25.0, 8.0]])
    >>> bool(stats["bpfi_db@kurtogram"][0] > 20), bool(stats["bpfo_db@kurtogram"][0] < 10)
    (True, True)
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"windows of shape {x.shape}: expected (w, n)")
    x = x - x.mean(axis=-1, keepdims=True)
    bearing_hz = np.asarray(bearing_hz, dtype=float).reshape(len(x), len(BASES))
    nyquist = np.broadcast_to(np.asarray(fs / 2 if nyquist_hz is None else nyquist_hz,
                                         dtype=float), (len(x),))
    lines_hz = line_frequencies(bearing_hz)
    columns: dict[str, np.ndarray] = {}
    prominence, floor = _kurtogram_band(x, fs, lines_hz, bearing_hz)
    columns.update(_named(prominence, KURTOGRAM_BAND))
    for name, (low, high) in FIXED_BANDS_HZ.items():
        if high < fs / 2:
            peak, background, _ = _band_levels(x, fs, (low, high), lines_hz)
            got = np.where((high <= nyquist)[:, None], level_db(peak, background), np.nan)
        else:
            got = np.full(lines_hz.shape, np.nan)
        columns.update(_named(got, name))
    columns["kurtosis"], columns["crest_factor_db"] = _time_domain(x, fs)
    kurtogram = fast_kurtogram(x, fs)
    columns["kurtogram_max"] = np.atleast_1d(kurtogram.best_kurtosis)
    columns["kurtogram_centre_hz"] = np.atleast_1d(kurtogram.best_center_hz)
    columns["kurtogram_bandwidth_hz"] = np.atleast_1d(kurtogram.best_bandwidth_hz)
    columns["envelope_floor_db"] = floor
    columns.update(zip(OCTAVES, _octave_shares(x, fs, nyquist).T))
    return pd.DataFrame({name: np.asarray(columns[name], dtype=float) for name in STATISTICS})


def _named(values: np.ndarray, band: str) -> dict[str, np.ndarray]:
    """{"<line>_db@<band>": column} of prominences (w, len(LINES))."""
    return {f"{line}_db@{band}": values[:, k] for k, line in enumerate(LINES)}
