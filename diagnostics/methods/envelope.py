"""The envelope method: squared-envelope spectrum in the kurtogram's band; the
prominence of the lines at BPFI (with its +-shaft sidebands), BPFO and 2 x BSF of every
bearing of the machine at the record's speed (:mod:`diagnostics.representations.lines`),
each line scored on the bearing where it stands highest, the fault located on the
bearing whose BPFI does. It fits only its three thresholds and the half-width of its
search window at BPFI, on the validation windows.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from datagen.dataset import CLASS_LINES, CLASSES, DatasetInfo
from datagen.dsp import MIN_SIGNAL_SAMPLES, demodulation_band
from datagen.validation import Field

from ..errors import ArgumentError, MethodError
from ..representations.envelope_lines import (DEFAULT_THRESHOLD_DB, BpfiDetection, detect_bpfi,
                                              detect_line, squared_envelope_spectrum)
from ..representations.lines import BearingLines, lines_of
from ..representations.windows import WindowSpec, is_finite_number
from .base import FAULTS, METHOD_FILE, SEATS, Method, check_positive_or_none, shortest_record

# The envelope line that marks each fault class, as (BearingLines field, multiple),
# from the fault kinds of the records layer.
FAULT_LINES = {label: (f"{line}_hz", multiple) for label, (line, multiple) in CLASS_LINES.items()}
THRESHOLD_GRID_DB = np.arange(0.0, 40.5, 0.5)
# The envelope's window when it chooses one: the shortest train or val record, up to
# this many samples (2.56 s at 25.6 kHz).
ENVELOPE_MAX_SAMPLES = 65536
# Half-widths (spectral bins) of the search window at BPFI that its fit tries on val;
# None is detect_bpfi's default, 2 % of BPFI and at least 2 bins (room for slip). A
# narrow window passes over the healthy lines a few bins off BPFI.
TOLERANCE_GRID_BINS = (None, 0.6, 1.0, 1.5)


def channel_scores(x: np.ndarray, fs: float, row: dict,
                   tolerances_bins: tuple[float | None, ...],
                   band_hz: tuple[float, float] | None = None,
                   envelope: tuple[np.ndarray, np.ndarray] | None = None
                   ) -> list[dict[str, float]]:
    """:func:`line_scores` and :func:`fault_location` of one window x (n,), one dict
    per tolerance (half-width of the search window at BPFI in spectral bins; None:
    detect_bpfi's default, 2 % of BPFI and at least 2 bins). Every bearing of the
    machine (``row``'s machine_bearings at its hp_speed_hz, never its fault columns) is
    looked at: each
    line scores its strongest bearing, and the fault is located on the bearing whose
    BPFI scores highest. The kurtogram and the envelope spectrum run once.
    ``band_hz``: the demodulation band (None: the kurtogram's, :func:`line_band`);
    ``envelope``: the squared envelope spectrum of x in that band, (freqs_hz,
    amplitudes), when the caller has it."""
    bearings = searchable_bearings(lines_of(row), fs)
    band_hz = line_band(x, fs, bearings) if band_hz is None else band_hz
    envelope = squared_envelope_spectrum(x, fs, band_hz) if envelope is None else envelope
    per_bearing = []
    for bearing in bearings:
        def bpfi(tolerance_hz: float | None, bearing=bearing) -> BpfiDetection:
            return detect_bpfi(x, fs, bearing.bpfi_hz, bearing.shaft_hz, band=band_hz,
                               tolerance_hz=tolerance_hz, envelope=envelope, harmonics=False)

        located = bpfi(None)
        location = {**fault_location(located), "located_at": "|".join(bearing.positions)}
        per_bearing.append([
            {**line_scores(located if tolerance is None else bpfi(tolerance * located.bin_hz),
                           bearing, band_hz, envelope), **location}
            for tolerance in tolerances_bins])
    return [strongest([scores[k] for scores in per_bearing])
            for k in range(len(tolerances_bins))]


def searchable_bearings(bearings: tuple[BearingLines, ...], fs: float
                        ) -> tuple[BearingLines, ...]:
    """The bearings whose BPFI and its sidebands the envelope can look at: shaft speed
    below BPFI (an inter-shaft bearing at a speed ratio near 1 turns too slowly
    against its shaft) and BPFI + shaft below fs/2."""
    usable = tuple(b for b in bearings
                   if b.shaft_hz < b.bpfi_hz and b.bpfi_hz + b.shaft_hz < fs / 2)
    if not usable:
        raise MethodError(f"no bearing of the machine has its BPFI sidebands below fs/2 = "
                          f"{fs / 2:g} Hz and above its shaft speed")
    return usable


def strongest(scores: list[dict]) -> dict:
    """Scores of several bearings or channels combined: each line's strongest
    prominence, and the fault's location where BPFI stands highest."""
    best = max(scores, key=lambda s: s["line_db_inner"])
    return {**best, **{f"line_db_{name}": max(s[f"line_db_{name}"] for s in scores)
                       for name in FAULT_LINES}}


def line_scores(decided: BpfiDetection, bearing: BearingLines, band_hz: tuple[float, float],
                envelope: tuple[np.ndarray, np.ndarray]) -> dict[str, float]:
    """Line prominences (dB) of one bearing, ``line_db_<class>``: at BPFI (the mean
    of the line's and its two ±shaft sidebands', as ``decided`` found them), BPFO and
    2 x BSF, searched within the BPFI window's half-width scaled to their
    frequencies, at least half a bin so that a window always holds a bin."""
    # An inner-race line comes with shaft-speed sidebands (the defect turns through
    # the load zone): score the three together, a missing line counting 0 dB.
    inner_db = np.mean([max(line.prominence_db, 0.0)
                        for line in (decided.fundamental, *decided.sidebands)])
    out = {"line_db_inner": float(inner_db)}
    freqs, spectrum = envelope
    for name, (field_name, mult) in FAULT_LINES.items():
        if name == "inner":                     # scored above, with its sidebands
            continue
        f0 = getattr(bearing, field_name) * mult
        tolerance_hz = max(decided.tolerance_hz * f0 / bearing.bpfi_hz, 0.5 * decided.bin_hz)
        found = detect_line(freqs, spectrum, f0, tolerance_hz) \
            if f0 < band_hz[1] - band_hz[0] else None
        out[f"line_db_{name}"] = found.prominence_db if found else -math.inf
    return out


def fault_location(located: BpfiDetection) -> dict[str, float]:
    """Where the fault line near BPFI lies, from a detection in detect_bpfi's default
    window (2 % of BPFI, at least 2 bins: room for slip) whatever the decision's
    window, so that its error against BPFI is measured, not bounded by the decision's
    search: ``estimated_fault_hz`` (Hz), ``line_db_bpfi``, the prominence of that
    line (dB; -inf when it is not a local maximum), and ``bin_hz``."""
    line = located.fundamental
    return {"estimated_fault_hz": located.estimated_fault_hz,
            "line_db_bpfi": line.prominence_db if line.local_max else -math.inf,
            "bin_hz": located.bin_hz}


def line_band(x: np.ndarray, fs: float, bearings: tuple[BearingLines, ...]
              ) -> tuple[float, float]:
    """The kurtogram's demodulation band (Hz) of a window x (n,), wide enough for the
    highest fault line of the machine's bearings plus a shaft-speed sideband."""
    top = max(getattr(b, field_name) * mult + b.shaft_hz
              for b in bearings for field_name, mult in FAULT_LINES.values())
    return demodulation_band(x, fs, 3 * top)


def window_scores(window: np.ndarray, row: dict,
                  tolerances_bins: tuple[float | None, ...] = (None,)) -> list[dict[str, float]]:
    """:func:`channel_scores` of a window (c, length) over its channels, one dict per
    tolerance, combined by :func:`strongest`."""
    per_channel = [channel_scores(x.astype(np.float64), row["window_fs"], row, tolerances_bins)
                   for x in window]
    return [strongest([channel[k] for channel in per_channel])
            for k in range(len(tolerances_bins))]


def score_windows(X: np.ndarray, meta: pd.DataFrame,
                  tolerances_bins: tuple[float | None, ...] = (None,)) -> list[pd.DataFrame]:
    """window_scores of every window X (n, c, length): one frame (n rows) per tolerance."""
    rows = meta.to_dict("records")
    per_window = [window_scores(x, row, tolerances_bins) for x, row in zip(X, rows)]
    return [pd.DataFrame([r[k] for r in per_window]) for k in range(len(tolerances_bins))]


def classify_lines(scores: pd.DataFrame, thresholds: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Predicted labels (n,) and class scores (n, 4) from line prominences: the fault
    whose line stands highest above its threshold, normal when none does."""
    margins = np.column_stack([scores[f"line_db_{name}"].to_numpy() - thresholds[name]
                               for name in FAULT_LINES])
    margins = np.nan_to_num(margins, nan=-1e3, neginf=-1e3)
    best = margins.max(axis=1)
    class_scores = np.column_stack([-best, margins])
    faults = [CLASSES.index(name) for name in FAULT_LINES]
    pred = np.where(best > 0, np.array(faults)[margins.argmax(axis=1)], CLASSES.index("normal"))
    return pred.astype(np.int64), class_scores


def macro_f1(scores: pd.DataFrame, y: np.ndarray, thresholds: dict[str, float]) -> float:
    """Macro-F1 over CLASSES of classify_lines on windows with true labels y (n,):
    sklearn's f1_score(labels=CLASSES, average="macro", zero_division=0), counted
    with numpy, since the threshold search calls it thousands of times."""
    pred, _ = classify_lines(scores, thresholds)
    k = len(CLASSES)
    confusion = np.bincount(np.asarray(y) * k + pred, minlength=k * k).reshape(k, k)
    tp = np.diag(confusion)
    denominator = confusion.sum(axis=0) + confusion.sum(axis=1)   # 2 tp + fp + fn
    f1 = np.divide(2 * tp, denominator, out=np.zeros(k), where=denominator > 0)
    return float(f1.mean())


def fit_thresholds(scores: pd.DataFrame, y: np.ndarray, sweeps: int = 3) -> dict[str, float]:
    """Thresholds (dB) that maximize macro-F1 on (validation) windows, by coordinate
    search over THRESHOLD_GRID_DB, starting from the noise-only default."""
    thresholds = {name: DEFAULT_THRESHOLD_DB for name in FAULT_LINES}
    best = macro_f1(scores, y, thresholds)
    for _ in range(sweeps):
        for name in FAULT_LINES:
            for value in THRESHOLD_GRID_DB:
                candidate = {**thresholds, name: float(value)}
                q = macro_f1(scores, y, candidate)
                if q > best + 1e-12:
                    best, thresholds = q, candidate
    return thresholds


class EnvelopeMethod(Method):
    """Looks at every channel it is given (default: both seats' vertical channels),
    so that a defect is heard on the seat nearest to it. Its window is the whole
    record where every train and val record holds it (length None, the default):
    a longer window narrows the bins, so a fault's line stands higher above the
    background spread over them. Parameters: ``seed``; ``tolerance_bins``, the search
    window's half-width at BPFI in spectral bins (None: chosen on the validation
    windows from TOLERANCE_GRID_BINS). Fitted: ``thresholds_db_`` (dB, per fault
    class) and ``tolerance_bins_``."""

    name = "envelope"
    PARALLEL = True
    PARAMS = {**Method.PARAMS,
              "tolerance_bins": Field(check=check_positive_or_none, default=None,
                                      doc="search window's half-width at BPFI (bins)")}
    DEFAULT_WINDOW = WindowSpec(length=None)
    ANY_CHANNELS = True

    def __init__(self, window: WindowSpec | None = None, **params):
        super().__init__(window, **params)
        if self.window.length is not None and self.window.length < MIN_SIGNAL_SAMPLES:
            raise ArgumentError(f"envelope: length = {self.window.length}: the kurtogram needs "
                                f"windows of at least {MIN_SIGNAL_SAMPLES} samples")

    def choose_window(self, dataset: DatasetInfo) -> WindowSpec:
        if self.window.channels is None:
            seats = tuple(c for c in SEATS if c in dataset.channels)
            self.window = self.window.replace(channels=seats or None)
        window = super().choose_window(dataset)
        if window.length is None:
            shortest = shortest_record(dataset, window)
            if shortest < MIN_SIGNAL_SAMPLES:
                raise MethodError(f"{dataset.root}: the train and val records hold {shortest} "
                                  "samples at the windows' rate; the envelope needs at least "
                                  f"{MIN_SIGNAL_SAMPLES}")
            self.window = window.replace(length=min(ENVELOPE_MAX_SAMPLES, shortest))
        return self.window

    def _fit(self, X, y, meta, validation=None):
        if validation is None:
            raise MethodError("envelope: fits its thresholds on validation windows; none given")
        X_val, y_val, meta_val = validation
        given = self.tolerance_bins
        self.candidates_ = candidates = (given,) if given is not None else TOLERANCE_GRID_BINS
        parts = self.map_blocks("_candidate_scores", X_val, meta_val)
        fits = []
        for k, tolerance in enumerate(candidates):
            scores = pd.concat([part[k] for part in parts], ignore_index=True)
            thresholds = fit_thresholds(scores, y_val)
            fits.append((macro_f1(scores, y_val, thresholds), tolerance, thresholds))
        best = max(fits, key=lambda fit: fit[0])     # the first of equals: the grid's order
        self.tolerance_bins_, self.thresholds_db_ = best[1], best[2]
        self.fit_summary_ = {
            "fitted_on": "val", "val_windows": int(len(y_val)), "thresholds_db": best[2],
            "tolerance_bins": best[1],
            "val_macro_f1_by_tolerance": {"default" if t is None else f"{t:g}": round(q, 4)
                                          for q, t, _ in fits}}
        return self

    def _candidate_scores(self, X: np.ndarray, meta: pd.DataFrame) -> list[pd.DataFrame]:
        """Line prominences of windows X (n, c, length) at every candidate tolerance."""
        return score_windows(X, meta, tolerances_bins=self.candidates_)

    def scores(self, X: np.ndarray, meta: pd.DataFrame) -> pd.DataFrame:
        """Line prominences of windows X (n, c, length) at the fitted tolerance."""
        return score_windows(X, meta, tolerances_bins=(self.tolerance_bins_,))[0]

    def _decide(self, X, meta):
        scores = self.scores(X, meta)
        return classify_lines(scores, self.thresholds_db_)[1], scores

    @staticmethod
    def evidence(scores: np.ndarray) -> np.ndarray:
        """(n, K) each fault class's own line over its fitted threshold (dB): the class
        scores of classify_lines, whose normal score is minus the largest of them."""
        return scores[:, FAULTS]

    @property
    def finding_threshold_db(self) -> float:
        """The inner-race threshold: BPFI counts as found above it (diagnostics.evaluation.findings)."""
        return self.thresholds_db_["inner"]

    def fitted_state(self):
        return {"thresholds_db": self.thresholds_db_, "tolerance_bins": self.tolerance_bins_}

    def load_state(self, state, rundir):
        thresholds, tolerance = state.get("thresholds_db"), state.get("tolerance_bins")
        if not (isinstance(thresholds, dict) and set(thresholds) == set(FAULT_LINES)
                and all(map(is_finite_number, thresholds.values()))):
            raise MethodError(f"{Path(rundir) / METHOD_FILE}: no fitted thresholds_db (a number "
                              "of dB) for " + ", ".join(FAULT_LINES))
        if tolerance is not None and not (is_finite_number(tolerance) and tolerance > 0):
            raise MethodError(f"{Path(rundir) / METHOD_FILE}: fitted tolerance_bins = "
                              f"{tolerance!r}: expected a positive number of bins or null")
        self.thresholds_db_, self.tolerance_bins_ = thresholds, tolerance
