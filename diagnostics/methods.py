"""The four diagnostic methods behind one interface: fit on a dataset's train (and
val) split, predict window scores on any split, save to and load from a run folder.

- ``envelope``: squared-envelope spectrum in the kurtogram's band; the prominence
  of the lines at BPFI, BPFO and 2 x BSF of every bearing of the machine at the
  record's speeds (:mod:`diagnostics.machine`). It fits only its three thresholds and
  the width of its search window at BPFI, on the validation split.
- ``features-rf`` / ``features-linear``: time-domain statistics and envelope
  amplitudes at the characteristic orders, into a random forest or a logistic
  regression (:mod:`diagnostics.features`).
- ``cnn``: a WDCNN on raw windows (:mod:`diagnostics.cnn`), early-stopped on val.

A run folder holds ``method.json`` (the method, its window options, what it was
trained on, its fitted thresholds) and the method's own files.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
import json
import math
import os
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import pandas as pd

from datagen.dataset import DatasetError, channel_names, first_line, read_records

from .envelope import (BpfiDetection, demodulation_band, detect_bpfi, detect_line,
                       squared_envelope_spectrum)
from .kurtogram import MIN_SIGNAL_SAMPLES
from .machine import BearingLines, machine_lines
from .windows import (CHANNEL_PREFERENCE, CLASSES, SPEED_COLUMN, WindowDataset, WindowSpec,
                      is_finite_number, load_windows, resampled_length, window_blocks,
                      window_rate)

METHODS = ("envelope", "features-rf", "features-linear", "cnn")
METHOD_FILE = "method.json"
# 2: the envelope and the features look at every bearing (machine_bearings); runs of
# version 1 read the faulted bearing's columns. The CNN, which reads samples only,
# loads from either.
METHOD_VERSION = 2
# The envelope line that marks each fault class, as (BearingLines field, multiple).
FAULT_LINES = {"inner": ("bpfi_hz", 1.0), "outer": ("bpfo_hz", 1.0),
               "rolling_element": ("bsf_hz", 2.0)}
THRESHOLD_GRID_DB = np.arange(0.0, 40.5, 0.5)
# The envelope's window when it chooses one: the shortest train or val record, up to
# this many samples (2.56 s at 25.6 kHz).
ENVELOPE_MAX_SAMPLES = 65536
# Half-widths (spectral bins) of the envelope's search window at BPFI that its fit
# tries on val; None is detect_bpfi's default, 2 % of BPFI and at least 2 bins (room
# for slip). A narrow window passes over the healthy lines a few bins off BPFI.
TOLERANCE_GRID_BINS = (None, 0.6, 1.0, 1.5)


class MethodError(DatasetError):
    """A run folder or method option that cannot be used, in one line."""


@dataclass
class Predictions:
    """Per-window results on one split: labels (n,), predicted labels (n,), scores
    (n, len(CLASSES)) (higher is more of that class), meta (one row per window), the
    channels read, and method-specific columns (n rows) such as the envelope's
    estimated fault frequency."""

    y_true: np.ndarray
    y_pred: np.ndarray
    scores: np.ndarray
    meta: pd.DataFrame
    channels: list[str]
    extra: pd.DataFrame = field(default_factory=pd.DataFrame)


@dataclass
class WindowOptions:
    """How a method cuts its windows: channels (None: the dataset's first preferred
    one), length (None: the method chooses when fitted) and overlap in samples,
    normalization, and the rate (Hz) windows are resampled to (None: each record's own)
    or the samples per shaft revolution they are order-tracked to, and the high-pass
    applied to records first (see WindowSpec)."""

    channels: list[str] | None = None
    length: int | None = 2048
    overlap: int = 0
    normalization: str = "none"
    target_fs: float | None = None
    samples_per_rev: float | None = None
    highpass_hz: float | None = None

    def for_dataset(self, root: str | Path, partial: bool = False) -> "WindowOptions":
        """These options with the channels of this dataset to use, so that methods
        carry across machines: None takes the dataset's first preferred channel; a
        single trained channel that the dataset lacks maps to that one too (acc_bR1_y
        on simulated data to acc_DE on CWRU). With ``partial`` (a method that takes any
        number of channels), the trained channels the dataset has are kept, or its
        first preferred one if none."""
        available = channel_names(root)
        preferred = [c for c in CHANNEL_PREFERENCE if c in available][:1] or available[:1]
        wanted = self.channels or preferred
        if all(c in available for c in wanted):
            channels = wanted
        elif partial or len(wanted) == 1:
            channels = [c for c in wanted if c in available] if partial else []
            channels = channels or preferred
        else:
            _check_channels(root, wanted, available)
        return WindowOptions(list(channels), self.length, self.overlap, self.normalization,
                             self.target_fs, self.samples_per_rev, self.highpass_hz)

    def require_channels(self, root: str | Path) -> None:
        """For training: every channel asked for is in the dataset (the mapping of
        :meth:`for_dataset` is for applying a trained method to another machine)."""
        _check_channels(root, self.channels or [], channel_names(root))

    def check(self) -> None:
        """DatasetError in one line for an option out of range (windows.WindowSpec);
        a length still to be chosen is checked once it is."""
        if self.length is None and not (isinstance(self.overlap, int) and self.overlap >= 0):
            raise DatasetError(f"overlap = {self.overlap!r}: expected an integer >= 0 (samples)")
        length = self.overlap + 2 if self.length is None else self.length
        WindowSpec(self.channels, length, *self._spec()[2:])

    def _spec(self) -> tuple:
        return (self.channels, self.length, self.overlap, self.normalization, self.target_fs,
                self.samples_per_rev, self.highpass_hz)

    def load(self, root: str | Path, split: str) -> tuple[np.ndarray, np.ndarray, pd.DataFrame]:
        """Every window of the split in memory (windows.load_windows)."""
        return load_windows(root, split, *self._spec())

    def blocks(self, root: str | Path, split: str
               ) -> Iterator[tuple[np.ndarray, np.ndarray, pd.DataFrame]]:
        """The same windows, block by block (windows.window_blocks)."""
        return window_blocks(root, split, *self._spec())


def _check_channels(root: str | Path, wanted: list[str], available: list[str]) -> None:
    missing = [c for c in wanted if c not in available]
    if missing:
        raise MethodError(f"{root}: no channel {missing[0]!r}; it has " + ", ".join(available))


def _workers() -> int:
    return max(1, os.cpu_count() or 1)


# --------------------------------------------------------------------------- envelope


def envelope_scores(x: np.ndarray, fs: float, row: dict, tolerance_bins: float | None = None,
                    band_hz: tuple[float, float] | None = None,
                    envelope: tuple[np.ndarray, np.ndarray] | None = None) -> dict[str, float]:
    """:func:`channel_scores` of one window x (n,) at one tolerance."""
    return channel_scores(x, fs, row, (tolerance_bins,), band_hz, envelope)[0]


def channel_scores(x: np.ndarray, fs: float, row: dict,
                   tolerances_bins: tuple[float | None, ...],
                   band_hz: tuple[float, float] | None = None,
                   envelope: tuple[np.ndarray, np.ndarray] | None = None
                   ) -> list[dict[str, float]]:
    """:func:`line_scores` and :func:`fault_location` of one window x (n,), one dict
    per tolerance (half-width of the search window at BPFI in spectral bins; None:
    detect_bpfi's default, 2 % of BPFI and at least 2 bins). Every bearing of the
    machine (``row``'s machine_bearings, never its fault columns) is looked at: each
    line scores its strongest bearing, and the fault is located on the bearing whose
    BPFI scores highest. The kurtogram and the envelope spectrum run once.
    ``band_hz``: the demodulation band (None: the kurtogram's, :func:`line_band`);
    ``envelope``: the squared envelope spectrum of x in that band, (freqs_hz,
    amplitudes), when the caller has it."""
    bearings = searchable_bearings(machine_lines(row), fs)
    band_hz = line_band(x, fs, bearings) if band_hz is None else band_hz
    envelope = squared_envelope_spectrum(x, fs, band_hz) if envelope is None else envelope
    per_bearing = []
    for bearing in bearings:
        def bpfi(tolerance_hz: float | None, bearing=bearing) -> BpfiDetection:
            return detect_bpfi(x, fs, bearing.bpfi_hz, bearing.shaft_hz, band=band_hz,
                               tolerance_hz=tolerance_hz, envelope=envelope)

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
    for name in ("outer", "rolling_element"):
        field_name, mult = FAULT_LINES[name]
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
    per_channel = [channel_scores(x.astype(np.float64), row["fs"], row, tolerances_bins)
                   for x in window]
    return [strongest([channel[k] for channel in per_channel])
            for k in range(len(tolerances_bins))]


def _score_chunk(args: tuple[np.ndarray, list[dict], tuple]) -> list[list[dict]]:
    X, rows, tolerances_bins = args
    return [window_scores(x, row, tolerances_bins) for x, row in zip(X, rows)]


def score_windows(X: np.ndarray, meta: pd.DataFrame, workers: int | None = None,
                  tolerances_bins: tuple[float | None, ...] = (None,)) -> list[pd.DataFrame]:
    """window_scores of every window X (n, c, length), in parallel: one frame (n rows)
    per tolerance."""
    rows = meta.to_dict("records")
    chunks = [(X[i:i + 64], rows[i:i + 64], tuple(tolerances_bins))
              for i in range(0, len(X), 64)]
    workers = workers or _workers()
    if workers == 1 or len(chunks) == 1:
        results = [_score_chunk(c) for c in chunks]
    else:
        with ProcessPoolExecutor(workers) as pool:
            results = list(pool.map(_score_chunk, chunks))
    per_window = [r for chunk in results for r in chunk]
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
    from .envelope import DEFAULT_THRESHOLD_DB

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


# --------------------------------------------------------------------------- methods


def balanced_weights(root: str | Path) -> list[float]:
    """Per-class weights (CLASSES order) inverse to the train split's record counts,
    averaging 1 over the records; a class absent from train gets weight 1."""
    counts = read_records(root, split="train", columns=["fault_type"])["fault_type"].value_counts()
    total, present = counts.sum(), len(counts)
    return [float(total / (present * counts[c])) if c in counts else 1.0 for c in CLASSES]



class Method:
    """Common interface. ``options`` are the window options; ``params`` what the
    method fitted or was configured with (JSON-ready)."""

    name: str = ""

    def __init__(self, options: WindowOptions, params: dict | None = None):
        self.options = options
        self.params = params or {}

    def _reject_unknown(self, name: str, accepted: tuple[str, ...], fitted: tuple[str, ...] = ()):
        """One clear error for a parameter outside ``accepted`` (what a user may set)
        and ``fitted`` (what the method's fit writes back)."""
        unknown = sorted(set(self.params) - set(accepted) - set(fitted))
        if unknown:
            raise MethodError(f"{name}: unknown parameter(s) {', '.join(unknown)}; expected "
                              + ", ".join(accepted))

    def fit(self, root: str | Path) -> dict:
        raise NotImplementedError

    def predict(self, root: str | Path, split: str) -> Predictions:
        raise NotImplementedError

    @staticmethod
    def _predict_blocks(options: WindowOptions, root: str | Path, split: str,
                        score: Callable[[np.ndarray, pd.DataFrame], tuple]) -> Predictions:
        """Predictions of a split scored block by block, so that it is never held in
        memory whole: ``score(X, meta)`` gives the block's predicted labels (k,),
        class scores (k, n_classes) and extra per-window columns (a frame, or None)."""
        parts = []
        for X, y, meta in options.blocks(root, split):
            parts.append((y, *score(X, meta), meta))
        y, pred, scores, extra, meta = zip(*parts)
        extra = [e for e in extra if e is not None]
        return Predictions(np.concatenate(y), np.concatenate(pred), np.concatenate(scores),
                           pd.concat(meta, ignore_index=True), options.channels,
                           pd.concat(extra, ignore_index=True) if extra else pd.DataFrame())

    def save_files(self, rundir: Path) -> None:
        """Write the method's own files (the fitted model) into rundir."""

    def load_files(self, rundir: Path) -> None:
        """Read them back."""

    def save(self, rundir: str | Path, trained_on: dict) -> Path:
        rundir = Path(rundir)
        rundir.mkdir(parents=True, exist_ok=True)
        self.save_files(rundir)
        info = {"method": self.name, "version": METHOD_VERSION, "options": self.options.__dict__,
                "params": self.params, "classes": list(CLASSES), "trained_on": trained_on}
        tmp = rundir / (METHOD_FILE + ".tmp")
        tmp.write_text(json.dumps(info, indent=2, default=_json_default) + "\n")
        tmp.replace(rundir / METHOD_FILE)
        return rundir


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


class EnvelopeMethod(Method):
    """Looks at every channel it is given (default: both seats' vertical channels),
    so that a defect is heard on the seat nearest to it. params: ``seed``;
    ``tolerance_bins``, the search window's half-width at BPFI (absent: chosen on val
    from TOLERANCE_GRID_BINS); and, once fitted, ``thresholds_db``."""

    name = "envelope"
    SEATS = ("acc_bR1_y", "acc_bL1_y")
    PARAMS = ("seed", "tolerance_bins")

    def __init__(self, options: WindowOptions, params: dict | None = None):
        super().__init__(options, params)
        self._reject_unknown(self.name, self.PARAMS, fitted=("thresholds_db",))
        tolerance = self.params.get("tolerance_bins")
        if tolerance is not None and not (is_finite_number(tolerance) and tolerance > 0):
            raise MethodError(f"envelope: tolerance_bins = {tolerance!r}: expected a positive "
                              "number of spectral bins")
        if options.length is not None and options.length < MIN_SIGNAL_SAMPLES:
            raise MethodError(f"envelope: length = {options.length}: the kurtogram needs "
                              f"windows of at least {MIN_SIGNAL_SAMPLES} samples")

    def _shortest_record(self, root) -> int:
        """Samples of the shortest train or val record at the rate its windows are cut."""
        o = self.options
        records = read_records(root, columns=["split", "n_samples", "fs", SPEED_COLUMN])
        records = records[records["split"].isin(("train", "val"))]
        if records.empty:
            raise MethodError(f"{root}: no train or val records to fit on")
        kinds = records.drop_duplicates(["n_samples", "fs", SPEED_COLUMN])
        return min(resampled_length(n, fs, window_rate(fs, o.target_fs, o.samples_per_rev, speed))
                   for n, fs, speed in zip(kinds["n_samples"], kinds["fs"], kinds[SPEED_COLUMN]))

    def load_files(self, rundir):
        thresholds = self.params.get("thresholds_db")
        if not (isinstance(thresholds, dict) and set(thresholds) == set(FAULT_LINES)
                and all(map(is_finite_number, thresholds.values()))):
            raise MethodError(f"{Path(rundir) / METHOD_FILE}: no fitted thresholds_db (a number "
                              "of dB) for " + ", ".join(FAULT_LINES))

    def fit(self, root):
        if self.options.channels is None:
            seats = [c for c in self.SEATS if c in channel_names(root)]
            self.options.channels = seats or None
        if self.options.length is None:
            # The whole record where every train and val record holds it: a longer
            # window narrows the bins, so a fault's line stands higher above the
            # background spread over them.
            shortest = self._shortest_record(root)
            if shortest < MIN_SIGNAL_SAMPLES:
                raise MethodError(f"{root}: the train and val records hold {shortest} samples "
                                  "at the windows' rate; the envelope needs at least "
                                  f"{MIN_SIGNAL_SAMPLES}")
            self.options.length = min(ENVELOPE_MAX_SAMPLES, shortest)
        X, y, meta = self.options.for_dataset(root, partial=True).load(root, "val")
        candidates = ((self.params["tolerance_bins"],) if "tolerance_bins" in self.params
                      else TOLERANCE_GRID_BINS)
        fits = []
        for tolerance, scores in zip(candidates, score_windows(X, meta,
                                                               tolerances_bins=candidates)):
            thresholds = fit_thresholds(scores, y)
            fits.append((macro_f1(scores, y, thresholds), tolerance, thresholds))
        best = max(fits, key=lambda fit: fit[0])     # the first of equals: the grid's order
        self.params["tolerance_bins"], self.params["thresholds_db"] = best[1], best[2]
        return {"fitted_on": "val", "val_windows": int(len(y)), "thresholds_db": best[2],
                "tolerance_bins": best[1],
                "val_macro_f1_by_tolerance": {"default" if t is None else f"{t:g}": round(q, 4)
                                              for q, t, _ in fits}}

    def scores(self, X: np.ndarray, meta: pd.DataFrame) -> pd.DataFrame:
        """Line prominences of windows X (n, c, length) at the fitted tolerance."""
        return score_windows(X, meta, tolerances_bins=(self.params.get("tolerance_bins"),))[0]

    def predict(self, root, split):
        def score(X, meta):
            scores = self.scores(X, meta)
            return (*classify_lines(scores, self.params["thresholds_db"]), scores)

        return self._predict_blocks(self.options.for_dataset(root, partial=True), root, split,
                                    score)


class FeatureMethod(Method):
    """features-rf and features-linear. params: ``seed``, and ``time_features``, the
    time-domain statistics to use (default all of features.TIME_FEATURES)."""

    PARAMS = ("seed", "time_features")

    def __init__(self, name: str, options: WindowOptions, params: dict | None = None):
        super().__init__(options, params)
        self._reject_unknown(name, self.PARAMS)
        from .features import TIME_FEATURES, check_time_features
        self.time_features = check_time_features(self.params.get("time_features", TIME_FEATURES))
        self.name = name
        self.pipeline = None

    def _frame(self, root, split) -> tuple[pd.DataFrame, np.ndarray]:
        """The feature frame of a split's windows (in memory) and their labels."""
        from .features import window_frame
        X, y, meta = self.options.for_dataset(root).load(root, split)
        return window_frame(X, meta), y

    def fit(self, root):
        from .features import make_pipeline
        self.pipeline = make_pipeline(self.name.split("-")[1], seed=self.params.get("seed", 0),
                                      time_features=self.time_features)
        frame, y = self._frame(root, "train")
        self.pipeline.fit(frame, y)
        val_frame, val_y = self._frame(root, "val")
        accuracy = float(np.mean(self.pipeline.predict(val_frame) == val_y))
        return {"train_windows": int(len(y)), "val_windows": int(len(val_y)),
                "val_accuracy": accuracy}

    def predict(self, root, split):
        from .features import window_frame

        def score(X, meta):
            scores = np.zeros((len(X), len(CLASSES)))
            scores[:, self.pipeline.classes_] = self.pipeline.predict_proba(window_frame(X, meta))
            return scores.argmax(axis=1).astype(np.int64), scores, None

        return self._predict_blocks(self.options.for_dataset(root), root, split, score)

    def save_files(self, rundir):
        import joblib
        joblib.dump(self.pipeline, rundir / "pipeline.joblib")

    def load_files(self, rundir):
        import joblib
        path = rundir / "pipeline.joblib"
        if not path.is_file():
            raise MethodError(f"{path}: missing (an incomplete run folder)")
        try:
            self.pipeline = joblib.load(path)
        except Exception as err:   # unpickling fails in many ways: name the file, once
            raise MethodError(f"{path}: unreadable ({type(err).__name__}: {first_line(err)})") \
                from None


class CNNMethod(Method):
    """params: ``seed``, ``batch_size`` (training windows per batch, default 64) and
    ``train``, a table of :class:`diagnostics.cnn.TrainConfig` keys."""

    name = "cnn"
    PARAMS = ("seed", "batch_size", "train")

    def __init__(self, options: WindowOptions, params: dict | None = None):
        super().__init__(options, params)
        from .cnn import TrainConfig
        self._reject_unknown(self.name, self.PARAMS, fitted=("history",))
        batch = self.params.get("batch_size", 64)
        if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
            raise MethodError(f"cnn: batch_size = {batch!r}: expected an integer >= 1")
        TrainConfig.from_dict(self.params.get("train", {}))   # a bad key fails here, early
        self.model = None

    def _stream(self, root, split, shuffle):
        from torch.utils.data import DataLoader
        o = self.options
        data = WindowDataset(root, split, o.channels, o.length, o.overlap, o.normalization,
                             o.target_fs, o.samples_per_rev, o.highpass_hz, shuffle=shuffle,
                             seed=self.params.get("seed", 0))
        return DataLoader(data, batch_size=self.params.get("batch_size", 64))

    def fit(self, root):
        from .cnn import TrainConfig, train_cnn
        # The network is tied to its inputs: fix the channels and the rate it learns at.
        if self.options.channels is None:
            self.options.channels = [c for c in CHANNEL_PREFERENCE if c in channel_names(root)][:1]
        if self.options.target_fs is None and self.options.samples_per_rev is None:
            rates = read_records(root, split="train", columns=["fs"])["fs"].unique()
            if len(rates) == 0:
                raise MethodError(f"{root}: no records in split train")
            if len(rates) != 1:
                raise MethodError(f"{root}: training records at several rates "
                                  f"({', '.join(f'{r:g}' for r in rates)} Hz); set target_fs "
                                  "or samples_per_rev")
            self.options.target_fs = float(rates[0])
        train_cfg = dict(self.params.get("train", {}))
        train_cfg.setdefault("seed", self.params.get("seed", 0))
        train_cfg.setdefault("class_weights", balanced_weights(root))
        train_cfg.setdefault("model", {})["in_channels"] = len(self.options.channels)
        self.model, history = train_cnn(self._stream(root, "train", True),
                                        self._stream(root, "val", False),
                                        TrainConfig.from_dict(train_cfg))
        self.params["history"] = history
        return {"best_epoch": history["best_epoch"], "epochs": len(history["epochs"]),
                "val_accuracy": history["epochs"][history["best_epoch"]]["val_accuracy"]}

    def predict(self, root, split):
        from .cnn import predict_proba

        def score(X, meta):
            scores = predict_proba(self.model, X)
            return scores.argmax(axis=1).astype(np.int64), scores, None

        return self._predict_blocks(self.options.for_dataset(root), root, split, score)

    def save_files(self, rundir):
        from .cnn import save_checkpoint
        save_checkpoint(rundir, self.model, {"window": self.options.__dict__})

    def load_files(self, rundir):
        from .cnn import load_checkpoint
        self.model, info = load_checkpoint(rundir)
        try:        # a run saved before an option existed has its default
            window = WindowOptions(**info.get("window", {})).__dict__
        except TypeError:
            window = None
        if window != self.options.__dict__:
            raise MethodError(f"{rundir}: {METHOD_FILE} and model.json give different window "
                              "options; the network reads the windows it was trained on")


def make_method(name: str, options: WindowOptions | None = None, params: dict | None = None) -> Method:
    """A fresh method by name (one of METHODS) with its default window options."""
    if name not in METHODS:
        raise MethodError(f"method {name!r}: expected one of " + ", ".join(METHODS))
    if options is None:
        # The envelope's length is set from the dataset when it is fitted.
        options = WindowOptions(length=None if name == "envelope" else 2048)
    if name == "envelope":
        return EnvelopeMethod(options, params)
    if name == "cnn":
        return CNNMethod(options, params)
    return FeatureMethod(name, options, params)


def load_method(rundir: str | Path) -> Method:
    """The trained method of a run folder."""
    rundir = Path(rundir)
    path = rundir / METHOD_FILE
    if not path.is_file():
        raise MethodError(f"{rundir}: no {METHOD_FILE}; not a trained run folder")
    try:
        info = json.loads(path.read_text())
        missing = [key for key in ("method", "options", "params") if key not in info]
        if missing:
            raise MethodError(f"{path}: no " + ", ".join(missing))
        version = info.get("version", 1)
        if version < METHOD_VERSION and info["method"] != "cnn":
            raise MethodError(f"{path}: a {info['method']} run of version {version}, which "
                              "read the faulted bearing's columns; train it again")
        options = WindowOptions(**info["options"])
        try:
            options.check()
        except DatasetError as err:
            raise MethodError(f"{path}: {err}") from None
        method = make_method(info["method"], options, info["params"])
    except (json.JSONDecodeError, TypeError) as err:
        raise MethodError(f"{path}: unreadable ({err})") from None
    method.load_files(rundir)
    return method
