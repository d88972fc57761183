"""Envelope analysis: the squared envelope spectrum in the kurtogram's band, and the
detection of its lines, BPFI with its sidebands and harmonics above all.

Functions of 1-D signals (any unit, e.g. m/s^2 or g) and a sampling rate ``fs`` in
Hz, built on the array DSP of :mod:`datagen.dsp`. The band to demodulate is the
fast kurtogram's best one (dsp.demodulation_band) unless given.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np

from datagen.dsp import (SignalError, as_signal, as_signals, check_band, demodulation_band,
                         envelope_spectrum)

__all__ = ["BpfiDetection", "LineDetection", "SignalError", "detect_bpfi", "detect_line",
           "envelope_order_features", "envelope_order_features_stack", "fault_comb_peak",
           "squared_envelope_spectrum"]

DEFAULT_THRESHOLD_DB = 13.0  # BPFI prominence that decides a fault (see detect_bpfi)


def _resolve_band(x: np.ndarray, fs: float, band, min_bandwidth_hz: float) -> tuple[float, float]:
    if band is None:
        return demodulation_band(x, fs, min_bandwidth_hz)
    try:
        low, high = band
    except (TypeError, ValueError):
        raise SignalError(f"band={band!r}: expected (low_hz, high_hz)") from None
    return check_band(fs, low, high)


def squared_envelope_spectrum(x, fs: float, band: tuple[float, float] | None = None,
                              min_bandwidth_hz: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of the squared envelope of ``x`` (n,) in ``band``.

    band: (low_hz, high_hz); None takes :func:`demodulation_band` for
        ``min_bandwidth_hz`` (an envelope band of width B carries envelope lines up to
        B only).
    Steps: band-pass (dsp.bandpass), |analytic signal|**2, mean removed, Hann
    window, real FFT. Scaling: 2 |X| / sum(window), so that a component A cos(2 pi f t)
    of the squared envelope gives a peak of height A at f (unit of x squared).
    Returns freqs_hz (n // 2 + 1,) spaced fs / n, and the amplitudes (same shape).
    """
    x = as_signal(x, fs, min_samples=16)
    return envelope_spectrum(x, fs, _resolve_band(x, fs, band, min_bandwidth_hz))


@dataclass(frozen=True)
class LineDetection:
    """A spectral line looked for at ``expected_hz``.

    found: the candidate bin (a local maximum within the tolerance, or the bin asked
    for) stands ``prominence_db`` >= the threshold above the local background;
    peak_hz: its bin; local_max: whether that bin is a local maximum (a line, not
    the flank of one); estimated_hz: refined by parabolic interpolation of the log
    amplitude when it is, else the bin; amplitude: its value;
    prominence_db: 20 log10(amplitude / median of the neighbourhood without the peak)
    (-inf, and NaN frequencies, when the tolerance window holds no local maximum).
    """

    expected_hz: float
    found: bool
    peak_hz: float
    local_max: bool
    estimated_hz: float
    amplitude: float
    prominence_db: float


def _bin_width(freqs: np.ndarray) -> float:
    return float(freqs[1] - freqs[0])


def detect_line(freqs, spectrum, expected_hz: float, tolerance_hz: float,
                threshold_db: float = 6.0, background_hz: float | None = None,
                candidate_hz: float | None = None) -> LineDetection:
    """Look for a line near ``expected_hz`` in an amplitude spectrum.

    freqs: (m,) evenly spaced, ascending (Hz); spectrum: (m,) amplitudes >= 0.
    The candidate is the largest local maximum within ``expected_hz +- tolerance_hz``
    (or, with ``candidate_hz``, the bin nearest to that frequency); its
    background is the median over ``+- background_hz`` around it (default
    max(20 bins, 10 tolerances)), bins within a tolerance of the peak left out; it is
    found when its prominence reaches ``threshold_db``.
    """
    freqs = np.asarray(freqs, dtype=float)
    spectrum = np.asarray(spectrum, dtype=float)
    if freqs.ndim != 1 or freqs.shape != spectrum.shape or freqs.size < 3:
        raise SignalError(f"freqs {freqs.shape} and spectrum {spectrum.shape}: expected two "
                          "1-D arrays of the same length >= 3")
    df = _bin_width(freqs)
    if not df > 0:
        raise SignalError("freqs: expected ascending, evenly spaced frequencies")
    if not (math.isfinite(expected_hz) and freqs[0] <= expected_hz <= freqs[-1]):
        raise SignalError(f"expected_hz={expected_hz!r}: outside the spectrum "
                          f"[{freqs[0]:g}, {freqs[-1]:g}] Hz")
    if not (math.isfinite(tolerance_hz) and tolerance_hz > 0):
        raise SignalError(f"tolerance_hz={tolerance_hz!r}: expected a positive number")
    if background_hz is None:
        background_hz = max(20 * df, 10 * tolerance_hz)

    bins = np.arange(freqs.size)
    near = _window_bins(freqs, expected_hz, tolerance_hz)
    local_max = near[(spectrum[near] > spectrum[near - 1]) & (spectrum[near] >= spectrum[near + 1])]
    if candidate_hz is not None and near.size:
        peak = int(near[np.argmin(np.abs(freqs[near] - candidate_hz))])
    elif local_max.size:
        peak = int(local_max[np.argmax(spectrum[local_max])])
    else:
        return LineDetection(expected_hz, False, math.nan, False, math.nan, 0.0, -math.inf)
    distance = np.abs(bins - peak) * df
    around = spectrum[(distance <= background_hz) & (distance > tolerance_hz)]
    background = float(np.median(around)) if around.size else 0.0
    amplitude = float(spectrum[peak])
    if background > 0:
        prominence = 20 * math.log10(amplitude / background) if amplitude > 0 else -math.inf
    else:
        prominence = math.inf if amplitude > 0 else -math.inf

    a, b, c = np.log(np.maximum(spectrum[peak - 1:peak + 2], np.finfo(float).tiny))
    curvature = a - 2 * b + c
    local = spectrum[peak] > spectrum[peak - 1] and spectrum[peak] >= spectrum[peak + 1]
    offset = 0.5 * (a - c) / curvature if local and curvature < 0 else 0.0
    return LineDetection(expected_hz, prominence >= threshold_db, float(freqs[peak]), bool(local),
                         float(freqs[peak] + offset * df), amplitude, prominence)


def _window_bins(freqs: np.ndarray, expected_hz: float, tolerance_hz: float) -> np.ndarray:
    """Indices of the bins within expected_hz +- tolerance_hz, the two ends excluded."""
    near = np.flatnonzero(np.abs(freqs - expected_hz) <= tolerance_hz)
    return near[(near > 0) & (near < freqs.size - 1)]


def _peak_db(freqs: np.ndarray, spectrum: np.ndarray, f_hz: float, spread: int) -> float:
    """Largest amplitude within ``spread`` bins of f_hz over the median of the 41 bins
    around, in dB, floored at 0."""
    df = _bin_width(freqs)
    centre = int(round((f_hz - freqs[0]) / df))
    if not spread <= centre < freqs.size - spread:
        return 0.0
    background = float(np.median(spectrum[max(centre - 20, 0):centre + 21]))
    peak = float(spectrum[centre - spread:centre + spread + 1].max())
    return 20 * math.log10(peak / background) if peak > background > 0 else 0.0


def fault_comb_peak(freqs, spectrum, expected_hz: float, tolerance_hz: float,
                    shaft_hz: float, harmonic_reach_hz: float) -> float:
    """The bin within ``expected_hz +- tolerance_hz`` that heads the strongest
    inner-race comb: the sum of the heights (dB over the local median) of the bin
    itself, of the lines within one bin of its sidebands f +- shaft_hz and of its
    harmonic 2 f (when 2 f <= harmonic_reach_hz). A line of another origin that
    happens to lie within the tolerance (a healthy line, a harmonic of another
    bearing) lacks the sidebands and the harmonic, so the fault's own line wins even
    against a taller one. Every bin competes, not only the local maxima: a weak line
    next to a tall one can sit on its flank. A winner on the flank of a local
    maximum next to it moves to that maximum. Returns the bin's frequency (Hz), NaN
    when the window holds no bin."""
    freqs = np.asarray(freqs, dtype=float)
    spectrum = np.asarray(spectrum, dtype=float)
    near = _window_bins(freqs, expected_hz, tolerance_hz)
    if near.size == 0:
        return math.nan

    def comb(f: float) -> float:
        members = [f - shaft_hz, f + shaft_hz] + ([2 * f] if 2 * f <= harmonic_reach_hz else [])
        return _peak_db(freqs, spectrum, f, 0) + sum(_peak_db(freqs, spectrum, g, 1)
                                                     for g in members)

    def is_peak(k: int) -> bool:
        return 0 < k < freqs.size - 1 and spectrum[k] > spectrum[k - 1] \
            and spectrum[k] >= spectrum[k + 1]

    head = int(max(near, key=lambda k: comb(freqs[k])))
    if not is_peak(head):
        peaks = [k for k in (head - 1, head + 1) if is_peak(k)]
        head = max(peaks, key=lambda k: spectrum[k]) if peaks else head
    return float(freqs[head])


@dataclass(frozen=True)
class BpfiDetection:
    """Result of :func:`detect_bpfi`.

    detected: score_db >= threshold_db; score_db: prominence of the BPFI line (dB);
    estimated_fault_hz: refined frequency of the BPFI candidate, the bin near BPFI
    that heads the strongest comb (:func:`fault_comb_peak`; NaN if none);
    error_hz: estimated_fault_hz - bpfi_hz; bin_hz: spectral resolution fs / n;
    tolerance_hz: half-width of the search windows; band_hz: (low, high) demodulated band; fundamental: the line at BPFI;
    harmonics: lines at 2x, 3x BPFI that fit in the envelope band; sidebands: the
    lines at BPFI - shaft_hz and BPFI + shaft_hz.
    """

    detected: bool
    score_db: float
    threshold_db: float
    estimated_fault_hz: float
    error_hz: float
    bin_hz: float
    tolerance_hz: float
    band_hz: tuple[float, float]
    fundamental: LineDetection
    harmonics: tuple[LineDetection, ...]
    sidebands: tuple[LineDetection, LineDetection]


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) \
            or not math.isfinite(value) or value <= 0:
        raise SignalError(f"{name}={value!r}: expected a positive number")
    return float(value)


def detect_bpfi(x, fs: float, bpfi_hz: float, shaft_hz: float,
                threshold_db: float = DEFAULT_THRESHOLD_DB, tolerance_hz: float | None = None,
                band: tuple[float, float] | None = None,
                min_bandwidth_hz: float | None = None,
                envelope: tuple[np.ndarray, np.ndarray] | None = None,
                harmonics: bool = True) -> BpfiDetection:
    """Is there an inner-race fault line at ``bpfi_hz`` in the envelope of ``x`` (n,)?

    shaft_hz: the rate (Hz) at which the defect turns through the load zone, the
        spacing of an inner-race fault's sidebands: the inner ring's own speed for a
        load fixed in space such as gravity (``order_reference_hz`` of a record);
    tolerance_hz: default max(2 bins, 2 % of bpfi_hz) (slip, speed error);
    band: envelope band (Hz); None: :func:`demodulation_band` for
        ``min_bandwidth_hz``, default 3 (bpfi_hz + shaft_hz) so that the
        fundamental, its sidebands and 2x BPFI survive the demodulation;
    envelope: (freqs_hz, amplitudes), the :func:`squared_envelope_spectrum` of x in
        ``band``, when the caller already has it (None: computed here);
    harmonics: False leaves the harmonics out (an empty tuple), for a caller that
        scores the fundamental and its sidebands only.
    threshold_db: decision level on the score, the prominence of the BPFI line over
        its local background. The default, 13 dB, is set on noise alone, not on any
        measured data: with noise, amplitude bins are about Rayleigh distributed (a
        bin 13 dB above the median has a probability ~1e-6), and in 400 records of
        Gaussian white or red noise of 120000 samples at 12 kHz (a 65-bin tolerance
        window, the widest in use) the score's 99th percentile was 10.7 dB and its
        maximum 11.9 dB (white noise, and red noise with its trend removed).
    """
    x = as_signal(x, fs, min_samples=16)
    bpfi_hz, shaft_hz = _positive("bpfi_hz", bpfi_hz), _positive("shaft_hz", shaft_hz)
    if shaft_hz >= bpfi_hz:
        raise SignalError(f"shaft_hz={shaft_hz:g}: must be below bpfi_hz={bpfi_hz:g}")
    if bpfi_hz + shaft_hz >= fs / 2:
        raise SignalError(f"bpfi_hz={bpfi_hz:g}: BPFI + shaft speed must stay below fs/2 = "
                          f"{fs / 2:g}")
    bin_hz = fs / x.size
    if tolerance_hz is None:
        tolerance_hz = max(2 * bin_hz, 0.02 * bpfi_hz)
    tolerance_hz = _positive("tolerance_hz", tolerance_hz)
    if min_bandwidth_hz is None:
        min_bandwidth_hz = 3 * (bpfi_hz + shaft_hz)
    band_hz = _resolve_band(x, fs, band, min_bandwidth_hz)
    freqs, spectrum = squared_envelope_spectrum(x, fs, band_hz) if envelope is None else envelope

    def line(f_hz: float, candidate_hz: float | None = None) -> LineDetection:
        return detect_line(freqs, spectrum, f_hz, tolerance_hz, threshold_db,
                           candidate_hz=candidate_hz)

    reach = min(band_hz[1] - band_hz[0], freqs[-1]) - tolerance_hz
    head = fault_comb_peak(freqs, spectrum, bpfi_hz, tolerance_hz, shaft_hz, reach)
    fundamental = line(bpfi_hz, None if math.isnan(head) else head)
    found_harmonics = tuple(line(k * bpfi_hz) for k in (2, 3)
                            if harmonics and k * bpfi_hz <= reach)
    sidebands = (line(bpfi_hz - shaft_hz), line(bpfi_hz + shaft_hz))
    score = fundamental.prominence_db
    return BpfiDetection(
        detected=bool(score >= threshold_db),
        score_db=score,
        threshold_db=float(threshold_db),
        estimated_fault_hz=fundamental.estimated_hz,
        error_hz=fundamental.estimated_hz - bpfi_hz,
        bin_hz=bin_hz,
        tolerance_hz=tolerance_hz,
        band_hz=band_hz,
        fundamental=fundamental,
        harmonics=found_harmonics,
        sidebands=sidebands,
    )


def envelope_order_features(x, fs: float, shaft_hz: float, orders: Sequence[float],
                            tolerance: float = 0.02,
                            band: tuple[float, float] | None = None) -> np.ndarray:
    """Squared-envelope-spectrum amplitudes at orders of the shaft speed, (len(orders),).

    Each feature is the largest amplitude within order * shaft_hz * (1 +- tolerance)
    (at least +- 1 bin), divided by the median of the spectrum over the envelope's
    support (0, bandwidth of the band]: dimensionless, comparable across speeds and
    gains. band: as in :func:`squared_envelope_spectrum`; None takes
    :func:`demodulation_band` wide enough to carry the highest order (1.5 x its
    frequency).
    """
    x = as_signal(x, fs, min_samples=16)
    return envelope_order_features_stack(x[None], fs, [shaft_hz], [orders], tolerance, band)[0]


def envelope_order_features_stack(X, fs: float, shaft_hz: Sequence[float],
                                  orders: Sequence[Sequence[float]], tolerance: float = 0.02,
                                  band: tuple[float, float] | None = None) -> list[np.ndarray]:
    """:func:`envelope_order_features` of every row of X (m, n) sampled at fs: row i
    at shaft speed shaft_hz[i] (Hz) with its own orders[i]. The same values, the
    kurtograms of the stack computed together and the rows that share a band filtered
    together. Returns m arrays, each (len(orders[i]),)."""
    X = as_signals(X, fs, min_samples=16)
    shafts = [_positive("shaft_hz", s) for s in shaft_hz]
    orders = [np.asarray(o, dtype=float) for o in orders]
    if len(shafts) != len(X) or len(orders) != len(X):
        raise SignalError(f"{len(X)} signals, {len(shafts)} shaft speeds and {len(orders)} "
                          "order lists: expected one each")
    for o in orders:
        if o.ndim != 1 or o.size == 0 or not np.all(np.isfinite(o) & (o > 0)):
            raise SignalError(f"orders={o.tolist()!r}: expected a non-empty list of positive "
                              "numbers")
    if not (0 < tolerance < 1):
        raise SignalError(f"tolerance={tolerance!r}: expected a fraction in (0, 1)")
    tops = np.array([o.max() * s * (1 + tolerance) for o, s in zip(orders, shafts)])
    for top, o, s in zip(tops, orders, shafts):
        if top >= fs / 2:
            raise SignalError(f"order {o.max():g} of {s:g} Hz is beyond fs/2 = {fs / 2:g}")
    if band is None:
        lows, highs = demodulation_band(X, fs, np.minimum(1.5 * tops, fs / 2))
    else:
        low, high = _resolve_band(X[0], fs, band, 0.0)
        lows, highs = np.full(len(X), low), np.full(len(X), high)
    out: list[np.ndarray] = [np.zeros(0)] * len(X)
    bands = np.column_stack([lows, highs])
    for low, high in np.unique(bands, axis=0):
        rows = np.flatnonzero((bands[:, 0] == low) & (bands[:, 1] == high))
        freqs, spectra = envelope_spectrum(X[rows], fs, (float(low), float(high)))
        support = (freqs > 0) & (freqs <= high - low)
        scales = np.median(spectra[:, support], axis=1) if support.any() else np.zeros(len(rows))
        bin_hz = _bin_width(freqs)
        for row, spectrum, scale in zip(rows, spectra, scales):
            half_bins = np.maximum(np.round(orders[row] * shafts[row] * tolerance / bin_hz), 1)
            centres = np.round(orders[row] * shafts[row] / bin_hz)
            peaks = np.array([spectrum[max(int(c - h), 0):int(c + h) + 1].max()
                              for c, h in zip(centres, half_bins)])
            out[row] = peaks / scale if scale > 0 else np.zeros_like(peaks)
    return out
