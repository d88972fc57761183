"""Line maps: a window's squared envelope spectrum read where one bearing's lines are.

For each band of a fixed stack (the envelope of the window band-passed there, as the
analytic signal of the band's part of its spectrum), the spectrum of the squared
envelope is taken on a log-frequency axis (each cell the largest bin it holds, so that
no line falls between cells) and divided by its own background (the median over +-
BACKGROUND of each line's frequency): a prominence in dB, which a gain, a resonance or
a sensor's response leaves unchanged. It is then read at a bearing's lines, each a few
harmonics of BPFI, BPFO, 2 x BSF, FTF and the inner ring's speed, with BPFI's +- shaft
and 2 x BSF's +- FTF sidebands, at offsets of +- a few percent around each (room for the
slip of the rolling elements): an array (bands, series, offsets) that is the same for
any bearing at any speed with the same lines as orders.

Functions of arrays; nothing here reads a dataset or imports torch.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.fft import next_fast_len

from .lines import BearingLines

# The stack of bands (Hz), each cut at 0.45 fs where the rate is lower.
BANDS_HZ = ((500.0, 1500.0), (1500.0, 3500.0), (3500.0, 7500.0), (7500.0, 12500.0))
HARMONICS = 3
OFFSETS = np.round(np.linspace(-0.06, 0.06, 13), 6)   # relative to each line
GRID_STEP = 0.005           # the log-frequency axis: 0.5 % a cell
BACKGROUND = 0.3            # the background's half-width, relative to the frequency
EDGE = 0.1                  # the band's raised-cosine edges, relative to its width
_TINY = 1e-30


@dataclass(frozen=True)
class Series:
    """A family of frequencies: k x line + sign x side, k = 1..harmonics (Hz from a
    BearingLines: the attribute names of line and side, side None for none)."""

    name: str
    line: str
    side: str | None = None
    sign: float = 0.0


SERIES = (
    *(Series(f"{name}", f"{name}_hz") for name in ("bpfi", "bpfo")),
    Series("2bsf", "bsf_hz"),
    Series("ftf", "ftf_hz"),
    Series("shaft", "shaft_hz"),
    Series("bpfi-shaft", "bpfi_hz", "shaft_hz", -1.0),
    Series("bpfi+shaft", "bpfi_hz", "shaft_hz", 1.0),
    Series("2bsf-ftf", "bsf_hz", "ftf_hz", -1.0),
    Series("2bsf+ftf", "bsf_hz", "ftf_hz", 1.0),
)
SHAPE = (len(BANDS_HZ), len(SERIES) * HARMONICS, len(OFFSETS))


def line_frequencies(bearing: BearingLines) -> np.ndarray:
    """(len(SERIES) * HARMONICS, len(OFFSETS)) the frequencies (Hz) a map reads for one
    bearing: harmonic k of each series, times (1 + offset)."""
    rows = []
    for series in SERIES:
        base = getattr(bearing, series.line) * (2.0 if series.name.startswith("2bsf") else 1.0)
        side = 0.0 if series.side is None else series.sign * getattr(bearing, series.side)
        rows += [(k * base + side) for k in range(1, HARMONICS + 1)]
    return np.asarray(rows)[:, None] * (1.0 + OFFSETS[None, :])


@lru_cache(maxsize=64)
def _bands(n: int, fs: float) -> tuple[tuple[int, np.ndarray] | None, ...]:
    """Per band of BANDS_HZ, on the rfft bins of n samples at fs: its first bin and its
    raised-cosine mask over its bins; None for a band that does not fit below 0.45 fs."""
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    out = []
    for low, high in BANDS_HZ:
        high = min(high, 0.45 * fs)
        if high <= low * 1.2:
            out.append(None)
            continue
        edge = EDGE * (high - low)
        first, last = np.searchsorted(freqs, [low - edge / 2, high + edge / 2])
        f = freqs[first:last]
        rise = np.clip((f - low) / edge + 0.5, 0.0, 1.0)
        fall = np.clip((high - f) / edge + 0.5, 0.0, 1.0)
        out.append((int(first), np.sin(0.5 * np.pi * rise) ** 2 * np.sin(0.5 * np.pi * fall) ** 2))
    return tuple(out)


def envelope_spectra(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """The squared envelope spectra of signals x (..., n) in every band of BANDS_HZ:
    (freqs (n // 2 + 1,), amplitudes (..., bands, n // 2 + 1)), Hann window, mean off;
    zero for a band that does not fit. Each band is demodulated at its own width: its
    bins, moved to zero frequency and inverted, give its envelope at a lower rate over
    the same time, so the spectra share the window's bins (up to that rate's half)."""
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[-1]
    spectrum = np.fft.rfft(x - x.mean(axis=-1, keepdims=True), axis=-1)
    out = np.zeros((*x.shape[:-1], len(BANDS_HZ), n // 2 + 1))
    for b, band in enumerate(_bands(n, float(fs))):
        if band is None:
            continue
        first, mask = band
        m = next_fast_len(2 * len(mask))
        baseband = np.zeros((*x.shape[:-1], m), dtype=complex)
        baseband[..., :len(mask)] = spectrum[..., first:first + len(mask)] * mask
        envelope = np.abs(np.fft.ifft(baseband, axis=-1)) ** 2
        window = _hann(m)
        found = np.abs(np.fft.rfft((envelope - envelope.mean(axis=-1, keepdims=True)) * window,
                                   axis=-1))
        keep = min(found.shape[-1], n // 2 + 1)
        # The same scaling as a full-rate envelope: 2 |X| / sum(window), the envelope's
        # level carried by the band's bins alone (x (2 / n) per bin) squared.
        out[..., b, :keep] = found[..., :keep] * (2.0 / window.sum()) * (2.0 * m / n) ** 2
    return np.fft.rfftfreq(n, 1.0 / fs), out


@lru_cache(maxsize=64)
def _hann(m: int) -> np.ndarray:
    return np.hanning(m)


@lru_cache(maxsize=64)
def _log_grid(n: int, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """The log-frequency cells of the rfft bins of n samples at fs: the cells' centre
    frequencies and each bin's cell (bins below the first cell go to it)."""
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    first = max(freqs[1], 0.5)
    cells = np.exp(np.arange(np.log(first), np.log(freqs[-1]), np.log1p(GRID_STEP)))
    of_bin = np.clip(np.searchsorted(cells, freqs[1:]), 0, len(cells) - 1)
    return cells, of_bin


def log_spectrum(freqs: np.ndarray, amplitude: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Spectra (..., m) on the log-frequency axis, each cell the largest of its bins:
    (cell frequencies (g,), log10 amplitudes (..., g)); the DC bin left out."""
    n = 2 * (freqs.size - 1)
    cells, of_bin = _log_grid(n, float(2 * freqs[-1]))
    level = np.log10(np.maximum(amplitude[..., 1:], _TINY))
    # The bins are in frequency order, so each cell's are one run of them.
    starts = np.flatnonzero(np.diff(of_bin, prepend=-1))
    pooled = np.full((*amplitude.shape[:-1], cells.size), -np.inf)
    pooled[..., of_bin[starts]] = np.maximum.reduceat(level, starts, axis=-1)
    return cells, _fill_empty(pooled)


def _fill_empty(pooled: np.ndarray) -> np.ndarray:
    """Cells no bin fell in take their nearest filled neighbour below."""
    empty = ~np.isfinite(pooled)
    if not empty.any():
        return pooled
    index = np.where(~empty, np.arange(pooled.shape[-1]), 0)
    np.maximum.accumulate(index, axis=-1, out=index)
    return np.take_along_axis(pooled, index, axis=-1)


def line_map(cells: np.ndarray, level: np.ndarray, bearing: BearingLines) -> np.ndarray:
    """(..., bands, series x harmonics, offsets) the log spectrum ``level`` (..., g)
    read at one bearing's lines (:func:`line_frequencies`) over its background there,
    the median over +- BACKGROUND of each line's frequency, in dB; 0 beyond the
    spectrum."""
    wanted = line_frequencies(bearing)
    log_wanted = np.log(np.where(wanted > 0, wanted, np.nan))     # a sideband below 0 Hz
    position = np.interp(log_wanted, np.log(cells), np.arange(cells.size),
                         left=np.nan, right=np.nan)
    inside = np.isfinite(position)
    index = np.where(inside, np.rint(np.nan_to_num(position)).astype(np.int64), 0)
    half = int(round(np.log1p(BACKGROUND) / np.log1p(GRID_STEP)))
    padded = np.pad(level, [(0, 0)] * (level.ndim - 1) + [(half, half)], mode="edge")
    around = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1, axis=-1)
    centre = index[:, index.shape[1] // 2]               # each line's own frequency
    background = np.median(around[..., centre, :], axis=-1)
    values = 10.0 * (level[..., index] - background[..., :, None])
    return np.where(inside, values, 0.0)


def window_maps(x: np.ndarray, fs: float, bearings: tuple[BearingLines, ...]) -> np.ndarray:
    """Line maps of signals x (c, n) at fs (Hz) for each bearing: (c, len(bearings),
    *SHAPE), in dB."""
    cells, level = log_spectrum(*envelope_spectra(x, fs))
    return np.stack([line_map(cells, level, bearing) for bearing in bearings], axis=1)
