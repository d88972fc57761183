"""Hand-crafted features of windows and the scikit-learn baselines built on them.

The transformers take either an array of windows, (n, c, length) or (n, length),
or a DataFrame from :func:`window_frame`: one row per window, its samples in the
``window`` column next to its metadata. :class:`EnvelopeOrderFeatures` needs the
DataFrame, because it reads each window's own rate (``window_fs``) and the lines of
the machine's bearings at its speed (``machine_bearings``, ``hp_speed_hz``): lines
at the record's own speeds carry across speeds, fixed Hz do not.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.ensemble import RandomForestClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import FeatureUnion, Pipeline
from sklearn.preprocessing import StandardScaler

from datagen.dataset import machine_of

from .lines import COLUMN as MACHINE_COLUMN, SPEED_COLUMN, BearingLines, machine_lines

TIME_FEATURES = ("rms", "std", "mean_abs", "peak_to_peak", "skewness", "kurtosis",
                 "crest_factor", "shape_factor", "impulse_factor", "clearance_factor")
# The statistics in m/s^2: they grow with the healthy response's level, which rises
# steeply with speed; the others are ratios and carry across speeds and gains.
ABSOLUTE_TIME_FEATURES = ("rms", "std", "mean_abs", "peak_to_peak")
FAULT_ORDERS = ("bpfi", "bpfo", "bsf", "ftf")
LINE_COLUMNS = ("window_fs", MACHINE_COLUMN, SPEED_COLUMN)
PIPELINES = ("rf", "linear")
FEATURE_SETS = ("time", "envelope")


def window_frame(X: np.ndarray, meta: pd.DataFrame) -> pd.DataFrame:
    """meta (one row per window) with the windows X (n, c, length) in a ``window`` column."""
    X = np.asarray(X)
    if X.ndim != 3 or len(X) != len(meta):
        raise ValueError(f"windows {X.shape} and meta ({len(meta)} rows): expected (n, c, length) "
                         "and n rows")
    frame = meta.reset_index(drop=True).copy()
    frame["window"] = list(X)
    return frame


def _windows(X) -> np.ndarray:
    """(n, c, length) float64 windows from an array or a window_frame."""
    if isinstance(X, pd.DataFrame):
        if "window" not in X:
            raise ValueError("DataFrame input: expected a 'window' column (see window_frame)")
        X = np.stack(X["window"].to_numpy()) if len(X) else np.zeros((0, 1, 0))
    X = np.asarray(X, dtype=np.float64)
    if X.ndim == 2:
        X = X[:, None, :]
    if X.ndim != 3 or X.shape[-1] < 2:
        raise ValueError(f"windows of shape {X.shape}: expected (n, c, length) or (n, length), "
                         "length >= 2")
    return X


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """num / den, 0 where den is 0 (a constant window)."""
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0)


def time_features(X) -> np.ndarray:
    """(n, c, length) windows -> (n, c, len(TIME_FEATURES)) statistics, in TIME_FEATURES order.

    kurtosis is Pearson's (3 for Gaussian noise, 1.5 for a sine); crest = peak / rms,
    shape = rms / mean|x|, impulse = peak / mean|x|, clearance = peak / mean(sqrt|x|)^2,
    with peak = max|x|. The ratios read 0 for a constant-zero window.
    """
    x = _windows(X)
    a = np.abs(x)
    rms = np.sqrt(np.mean(x ** 2, axis=-1))
    centred = x - x.mean(axis=-1, keepdims=True)
    var = np.mean(centred ** 2, axis=-1)
    std = np.sqrt(var)
    mean_abs = a.mean(axis=-1)
    peak = a.max(axis=-1)
    feats = {
        "rms": rms,
        "std": std,
        "mean_abs": mean_abs,
        "peak_to_peak": x.max(axis=-1) - x.min(axis=-1),
        "skewness": _ratio(np.mean(centred ** 3, axis=-1), std ** 3),
        "kurtosis": _ratio(np.mean(centred ** 4, axis=-1), var ** 2),
        "crest_factor": _ratio(peak, rms),
        "shape_factor": _ratio(rms, mean_abs),
        "impulse_factor": _ratio(peak, mean_abs),
        "clearance_factor": _ratio(peak, np.mean(np.sqrt(a), axis=-1) ** 2),
    }
    return np.stack([feats[name] for name in TIME_FEATURES], axis=-1)


def check_time_features(names: Sequence[str]) -> tuple[str, ...]:
    """names as a tuple, if they are distinct TIME_FEATURES (at least one)."""
    names = tuple(names) if isinstance(names, (list, tuple)) else (names,)
    unknown = [n for n in names if n not in TIME_FEATURES]
    if not names or unknown or len(set(names)) != len(names):
        raise ValueError(f"time_features = {list(names)!r}: expected distinct names among "
                         + ", ".join(TIME_FEATURES))
    return names


class TimeFeatures(TransformerMixin, BaseEstimator):
    """Time-domain statistics of every channel, those in ``names`` (default all
    TIME_FEATURES, in that order): (n, c * len(names)) out."""

    # The class default also serves pipelines saved before ``names`` existed: all ten.
    names: Sequence[str] = TIME_FEATURES

    def __init__(self, names: Sequence[str] = TIME_FEATURES):
        self.names = names

    def _columns(self) -> list[int]:
        return [TIME_FEATURES.index(n) for n in check_time_features(self.names)]

    def fit(self, X, y=None):
        self._columns()
        self.n_channels_ = _windows(X).shape[1]
        return self

    def transform(self, X) -> np.ndarray:
        feats = time_features(X)
        if feats.shape[1] != self.n_channels_:
            raise ValueError(f"windows with {feats.shape[1]} channels: fitted on {self.n_channels_}")
        return feats[:, :, self._columns()].reshape(len(feats), -1)

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        return np.array([f"ch{c}_{TIME_FEATURES[i]}" for c in range(self.n_channels_)
                         for i in self._columns()])


class EnvelopeOrderFeatures(TransformerMixin, BaseEstimator):
    """Squared-envelope-spectrum amplitudes at the lines where bearing faults show:
    1x shaft, BPFI, BPFO, BSF and FTF, each with harmonics 1..``harmonics``, and
    BPFI +- 1x shaft (the inner-race sidebands) if ``sidebands``; each line is looked
    up on every bearing of the machine (:mod:`diagnostics.machine`, each with its
    own inner ring's speed) and the strongest kept, so that the features neither
    depend on nor reveal which bearing is at fault.

    Input: a :func:`window_frame` DataFrame with the columns ``window``,
    ``window_fs`` (Hz), ``machine_bearings`` and ``hp_speed_hz``. Output: (n, c * n_lines), log10 of the amplitudes
    (floored at 1e-6) if ``log``. func: ``f(x (length,), fs, shaft_hz, orders) ->
    (n_orders,)``; None uses
    :func:`diagnostics.representations.envelope_lines.envelope_order_features_stack` on the
    windows of each rate at once (the same values).
    Lines above the window's Nyquist rate are left out of the lookup and read 0 (the
    floor, under ``log``).
    """

    def __init__(self, harmonics: int = 3, sidebands: bool = True, log: bool = True,
                 func: Callable | None = None):
        self.harmonics = harmonics
        self.sidebands = sidebands
        self.log = log
        self.func = func

    def _line_terms(self) -> list[tuple[str, str, int, int]]:
        """(feature name, base line, multiplier, offset): multiplier x base + offset x shaft."""
        terms = [(f"{base}_{k}x", base, k, 0) for base in ("shaft", *FAULT_ORDERS)
                 for k in range(1, self.harmonics + 1)]
        if self.sidebands:
            terms += [("bpfi_minus_shaft", "bpfi", 1, -1), ("bpfi_plus_shaft", "bpfi", 1, 1)]
        return terms

    def _line_hz(self, bearings: tuple[BearingLines, ...]) -> np.ndarray:
        """(n_bearings, n_lines) frequencies (Hz) of the lines on each bearing."""
        def base(b: BearingLines, name: str) -> float:
            return b.shaft_hz if name == "shaft" else getattr(b, f"{name}_hz")
        return np.array([[k * base(b, name) + offset * b.shaft_hz
                          for _, name, k, offset in self._line_terms()] for b in bearings])

    def _check(self, X) -> pd.DataFrame:
        if isinstance(self.harmonics, bool) or not isinstance(self.harmonics, (int, np.integer)) \
                or self.harmonics < 1:
            raise ValueError(f"harmonics = {self.harmonics!r}: expected an integer >= 1")
        if not isinstance(X, pd.DataFrame):
            raise ValueError("EnvelopeOrderFeatures: expected a DataFrame from window_frame "
                             f"(windows with {', '.join(LINE_COLUMNS)} columns)")
        missing = [c for c in ("window", *LINE_COLUMNS) if c not in X]
        if missing:
            raise ValueError("EnvelopeOrderFeatures: missing column(s) " + ", ".join(missing))
        return X

    def fit(self, X, y=None):
        self.n_channels_ = _windows(self._check(X)).shape[1]
        return self

    def transform(self, X) -> np.ndarray:
        frame = self._check(X)
        windows = _windows(frame)
        if windows.shape[1] != self.n_channels_:
            raise ValueError(f"windows with {windows.shape[1]} channels: fitted on "
                             f"{self.n_channels_}")
        fs = frame["window_fs"].to_numpy(dtype=float)
        n_lines = len(self._line_terms())
        out = np.zeros((len(windows), self.n_channels_, n_lines))
        lines: dict[tuple, tuple[float, np.ndarray]] = {}    # per machine: shaft, line_hz
        rows = []           # (window, channel, fs, shaft, line_hz, usable) to look up
        for i, (window, machine, speed) in enumerate(zip(windows, frame[MACHINE_COLUMN],
                                                          frame[SPEED_COLUMN])):
            key = (machine_of(machine), float(speed))
            if key not in lines:
                bearings = machine_lines(*key)
                lines[key] = bearings[0].shaft_hz, self._line_hz(bearings)
            # One lookup for every bearing's lines, as orders of the first one's shaft;
            # it reaches a line's frequency x (1 + tolerance): keep a 5 % margin below
            # Nyquist.
            shaft, line_hz = lines[key]
            usable = (line_hz > 0) & (line_hz * 1.05 < fs[i] / 2)
            if usable.any():
                rows += [(i, c, fs[i], shaft, line_hz, usable) for c in range(len(window))]
        for (i, c, _, _, line_hz, usable), found in zip(rows, self._look_up(windows, rows)):
            amps = np.zeros(line_hz.shape)
            amps[usable] = found
            out[i, c] = amps.max(axis=0)
        if self.log:
            out = np.log10(np.maximum(out, 1e-6))
        return out.reshape(len(out), -1)

    def _look_up(self, windows: np.ndarray, rows: list) -> list[np.ndarray]:
        """The envelope amplitudes at the usable lines of every row (window, channel):
        ``func`` row by row, or by default the stacked envelope_order_features of the
        rows of each rate at once."""
        def orders(row):
            _, _, _, shaft, line_hz, usable = row
            return line_hz[usable] / shaft

        if self.func is not None:
            return [self.func(windows[i, c], fs, shaft, orders(row))
                    for row in rows for i, c, fs, shaft, _, _ in [row]]
        from .envelope_lines import envelope_order_features_stack
        found: list = [None] * len(rows)
        for rate in {row[2] for row in rows}:
            picks = [k for k, row in enumerate(rows) if row[2] == rate]
            stack = np.stack([windows[rows[k][0], rows[k][1]] for k in picks])
            values = envelope_order_features_stack(stack, rate, [rows[k][3] for k in picks],
                                                   [orders(rows[k]) for k in picks])
            for k, value in zip(picks, values):
                found[k] = value
        return found

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        return np.array([f"ch{c}_env_{name}" for c in range(self.n_channels_)
                         for name, _, _, _ in self._line_terms()])


def make_pipeline(kind: str = "rf", features: Sequence[str] = FEATURE_SETS, seed: int = 0,
                  envelope_func: Callable | None = None,
                  time_features: Sequence[str] = TIME_FEATURES) -> Pipeline:
    """A feature baseline: the chosen feature sets side by side, then a classifier.

    kind: ``rf`` (RandomForestClassifier, 300 trees, all cores; trees need no
    scaling) or ``linear`` (StandardScaler + multinomial LogisticRegression), both
    with classes weighted inversely to their frequency in the training data.
    features: ``time`` (:class:`TimeFeatures`) and/or ``envelope``
    (:class:`EnvelopeOrderFeatures`, which needs window_frame input); seed fixes
    the classifier's randomness. envelope_func: passed to EnvelopeOrderFeatures;
    time_features: the statistics TimeFeatures computes.
    """
    if kind not in PIPELINES:
        raise ValueError(f"pipeline {kind!r}: expected one of " + ", ".join(PIPELINES))
    features = tuple(features)
    if not features or any(f not in FEATURE_SETS for f in features) or len(set(features)) != len(features):
        raise ValueError(f"features = {list(features)!r}: expected distinct names among "
                         + ", ".join(FEATURE_SETS))
    time_features = check_time_features(time_features)
    makers = {"time": lambda: TimeFeatures(time_features),
              "envelope": lambda: EnvelopeOrderFeatures(func=envelope_func)}
    union = FeatureUnion([(name, makers[name]()) for name in features])
    return Pipeline([("features", union), *classifier_steps(kind, seed)])


def classifier_steps(kind: str, seed: int = 0) -> list[tuple[str, object]]:
    """The steps after the features: ``rf``, a random forest (300 trees, all cores;
    trees need no scaling), or ``linear``, a StandardScaler and a multinomial logistic
    regression; both weigh the classes inversely to their frequency."""
    if kind == "rf":
        return [("classifier", RandomForestClassifier(n_estimators=300, n_jobs=-1,
                                                      class_weight="balanced",
                                                      random_state=seed))]
    return [("scaler", StandardScaler()),
            ("classifier", LogisticRegression(max_iter=2000, class_weight="balanced",
                                              random_state=seed))]
