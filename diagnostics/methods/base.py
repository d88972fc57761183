"""The estimator interface of the diagnostic methods, in the scikit-learn mould, and
their run folders.

A method is built from a :class:`~diagnostics.representations.windows.WindowSpec` and
its parameters (declared once, in ``PARAMS``, as :class:`datagen.validation.Field`
objects; each is an attribute of the method, so that ``get_params``, ``set_params`` and
``sklearn.base.clone`` work on it), is fitted on windows ``fit(X, y, meta,
validation=(X_val, y_val, meta_val))``, which also sets its alarm on the healthy
validation windows (:mod:`.alarm`), and then scores windows: ``decision_function(X,
meta)`` (n, n_classes), higher is more of that class, and ``predict(X, meta)``: normal
unless a fault class's evidence exceeds its alarm threshold, else the likeliest of the
classes that do (without an alarm: the argmax). X is an array (n, c, length) or a lazy
:class:`~diagnostics.representations.windows.WindowArray`, which methods read block by
block; meta holds one row per window, its inputs only (windows.INPUT_COLUMNS: its rate
``window_fs``, its record's index and rate, its machine's speeds and bearings): the
evaluation holds the truth, and ``fit`` is given the truth columns its class names in
``FIT_LABELS`` besides the labels y, nothing more. What fit learns lives in attributes
with a trailing underscore, saved with ``save(rundir)`` and read back by
:func:`load_method`.

A run folder holds ``method.json`` (the method, its window, parameters, fitted
state, classes, what it was trained on, and the method's own files with their
sha256, checked when it is loaded: :mod:`diagnostics.runfolder`) and those files.
"""
from __future__ import annotations

import collections
import copy
import inspect
import itertools
import warnings
import json
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator

from datagen.dataset import CLASSES, DatasetInfo, write_atomic
from datagen.dsp import resampled_length
from datagen.generation.executors import run_jobs
from datagen.progress import progress_bar
from datagen.validation import Field, check_value

from ..errors import ArgumentError, DiagnosticsWarning, MethodError
from ..representations.windows import (BLOCK_SAMPLES, WindowArray, WindowSpec, inputs_of,
                                       is_finite_number, iter_blocks)
from ..runfolder import FILES, METHOD_FILE, file_digests
from .alarm import calibrate as calibrate_alarm

# 4: method.json lists the method's files with their sha256; 5: the calibrated alarm;
# 6: the alarm per fault class, set for a confidence (method.json's "alarm").
METHOD_VERSION = 6
FAULTY_SCORE = "faulty_score"
NORMAL = CLASSES.index("normal")
FAULTS = [i for i in range(len(CLASSES)) if i != NORMAL]     # the evidence's columns


def check_seed(where: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2 ** 32:
        raise ArgumentError(f"{where} = {value!r}: expected an integer from 0 to 2**32 - 1")
    return value


SEED = Field(check=check_seed, default=0, doc="seed of every random choice")


def check_alarm_rate(where: str, value: Any) -> float | None:
    if value == "none":                 # TOML has no null
        return None
    if value is not None and not (is_finite_number(value) and 0 < value < 1):
        raise ArgumentError(f"{where} = {value!r}: expected a false-alarm rate in (0, 1), or "
                            "none for the classifier's own choice")
    return value


# Healthy or not is decided by a threshold per fault class on its evidence, set on the
# validation windows of healthy machines for this rate of false alarms (diagnostics.
# methods.alarm), with confidence 1 - false_alarm_delta.
ALARM = Field(check=check_alarm_rate, default=0.05,
              doc="false-alarm rate the alarm's thresholds are set for on the validation "
                  "split's healthy windows (none: the largest class score decides)")


def check_delta(where: str, value: Any) -> float:
    if not (is_finite_number(value) and 0 < value < 1):
        raise ArgumentError(f"{where} = {value!r}: expected a probability in (0, 1)")
    return float(value)


ALARM_DELTA = Field(check=check_delta, default=0.1,
                    doc="chance that the false-alarm rate on healthy windows to come "
                        "exceeds false_alarm_rate (the alarm holds with confidence "
                        "1 - false_alarm_delta)")


def check_positive_or_none(where: str, value: Any) -> float | None:
    if value is not None and not (is_finite_number(value) and value > 0):
        raise ArgumentError(f"{where} = {value!r}: expected a positive number")
    return value


# Both seats' vertical channels: where a method that reads every channel it is given
# looks by default, so that a defect is heard on the seat nearest to it.
SEATS = ("acc_bR1_y", "acc_bL1_y")


def shortest_record(dataset: DatasetInfo, window: WindowSpec) -> int:
    """Samples of the shortest train or val record at the rate its windows are cut."""
    records = dataset.read(columns=["n_samples", "fs", "hp_speed_hz"], split=("train", "val"))
    if records.empty:
        raise MethodError(f"{dataset.root}: no train or val records to fit on")
    kinds = records.drop_duplicates(["n_samples", "fs", "hp_speed_hz"])
    return min(resampled_length(n, fs, window.window_fs(fs, speed))
               for n, fs, speed in zip(kinds["n_samples"], kinds["fs"], kinds["hp_speed_hz"]))


class Method(BaseEstimator):
    """Common interface; see the module's docstring. Subclasses set ``name``,
    ``PARAMS``, ``DEFAULT_WINDOW`` and implement :meth:`_fit` and :meth:`_decide`.
    Each class's signature (``inspect.signature``, ``help``) lists ``window`` and its
    PARAMS as keyword parameters with their defaults."""

    name: ClassVar[str] = ""
    PARAMS: ClassVar[dict[str, Field]] = {"seed": SEED, "false_alarm_rate": ALARM,
                                          "false_alarm_delta": ALARM_DELTA}
    DEFAULT_WINDOW: ClassVar[WindowSpec] = WindowSpec()
    # Whether the method takes any number of channels (on a dataset lacking some of
    # those it was trained on, it keeps the ones there are).
    ANY_CHANNELS: ClassVar[bool] = False
    # Whether its blocks of windows are worth scoring in worker processes (numpy and
    # scipy work per window; a CNN uses torch's threads instead).
    PARALLEL: ClassVar[bool] = False
    # The truth columns fit may read besides the labels (e.g. "fault_width_mm"): none.
    FIT_LABELS: ClassVar[tuple[str, ...]] = ()
    # The inner-race score threshold (dB) above which the evaluation counts BPFI as
    # found, for a method whose extra columns locate it (the envelope); else None.
    finding_threshold_db: float | None = None

    def fit_labels(self) -> tuple[str, ...]:
        """The truth columns fit reads besides the labels (FIT_LABELS, or what the
        method's parameters ask for)."""
        return self.FIT_LABELS
    # Whether its blocks of windows (and a CNN's epochs) show a progress bar.
    progress: bool = False

    def __init_subclass__(cls, **kwargs: Any):
        super().__init_subclass__(**kwargs)
        keyword = inspect.Parameter.KEYWORD_ONLY
        cls.__signature__ = inspect.Signature(
            [inspect.Parameter("window", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=None,
                               annotation="WindowSpec | None")]
            + [inspect.Parameter(name, keyword, default=spec.default)
               for name, spec in cls.PARAMS.items()])

    def __init__(self, window: WindowSpec | None = None, **params: Any):
        self.workers, self.client = None, None
        self.window = self.DEFAULT_WINDOW if window is None else window
        self.set_params(**{name: spec.default for name, spec in self.PARAMS.items()
                           if name not in params}, **params)

    @property
    def params(self) -> dict[str, Any]:
        """The method's parameters, ``PARAMS`` order (method.json's ``params``)."""
        return {name: getattr(self, name) for name in self.PARAMS}

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """Every constructor argument: ``window`` and the parameters (defaults included);
        with ``deep``, also each key of a table parameter as ``name__key`` (the CNN's
        ``train__epochs``), as scikit-learn names nested settings."""
        out = {"window": self.window, **self.params}
        if deep:
            for name, value in self.params.items():
                if isinstance(value, dict):
                    out.update(_flattened(value, name))
        return out

    def set_params(self, **params: Any) -> "Method":
        """Set ``window`` and parameters, each checked (ArgumentError naming it), a key
        of a table parameter as ``name__key`` (``train__model__dropout``); returns
        self."""
        for key in [k for k in params if "__" in k]:
            name, *path = key.split("__")
            if not isinstance(self.PARAMS.get(name) and self.PARAMS[name].default, dict):
                raise ArgumentError(f"{self.name}: {key}: {name} is not a table parameter")
            table = params.setdefault(name, copy.deepcopy(getattr(self, name)))
            for part in path[:-1]:
                table = table.setdefault(part, {})
            table[path[-1]] = params.pop(key)
        unknown = sorted(set(params) - set(self.PARAMS) - {"window"})
        if unknown:
            raise ArgumentError(f"{self.name}: unknown parameter(s) {', '.join(unknown)}; "
                                "expected " + ", ".join(self.PARAMS))
        if "window" in params:
            window = params.pop("window")
            if not isinstance(window, WindowSpec):
                raise ArgumentError(f"window = {str(window)[:60]}: expected a WindowSpec")
            self.window = window
        for name, value in params.items():
            setattr(self, name, check_value(name, value, self.PARAMS[name], ArgumentError))
        return self

    def set_execution(self, workers: int | None = None, client=None) -> "Method":
        """Where the blocks of a PARALLEL method run: ``workers`` local processes
        (default every core, 1: in this process) or a Dask ``client``
        (datagen.generation.executors); the results are the same wherever they run."""
        self.workers, self.client = workers, client
        return self

    def show_progress(self, show: bool = True) -> "Method":
        """Draw a progress bar (on stderr, with the time left) over the windows that
        fit and decide work through, and over a CNN's epochs; returns self."""
        self.progress = show
        return self

    def map_blocks(self, name: str, X, meta: pd.DataFrame,
                   block_samples: int | None = BLOCK_SAMPLES) -> list:
        """``getattr(self, name)(block, rows)`` of every block of windows X, in order: in
        worker processes or on Dask for a PARALLEL method, else here. Local worker
        processes read their blocks of a WindowArray from the shards themselves (reading
        and resampling cost as much as most methods' work); Dask workers, which may not
        see the dataset's folder, are sent the blocks."""
        sizes: collections.deque[int] = collections.deque()   # windows per block, in order
        ranges = X.block_ranges(block_samples) if isinstance(X, WindowArray) else []
        if self.PARALLEL and self.client is None and len(ranges) > 1:
            def read_jobs():
                for start, stop, first, end in ranges:
                    sizes.append(stop - start)
                    yield name, (first, end), meta.iloc[start:stop].reset_index(drop=True)

            results = run_jobs(_read_and_call, read_jobs(), shared=(self, X.reader()),
                               workers=self.workers, ordered=True, preload=(__name__,))
        else:
            def jobs():
                for block, rows in iter_blocks(X, meta, block_samples):
                    sizes.append(len(rows))
                    yield name, block, rows

            blocks = jobs()
            first = list(itertools.islice(blocks, 2))
            if not self.PARALLEL or len(first) < 2:      # one block: nothing to share out
                results = (_call_block(self, job) for job in itertools.chain(first, blocks))
            else:
                results = run_jobs(_call_block, itertools.chain(first, blocks), shared=self,
                                   workers=self.workers, client=self.client, ordered=True,
                                   preload=(__name__,))
        done = []
        with progress_bar(total=len(X), show=self.progress, unit="window",
                          desc=f"{self.name} {name.strip('_').replace('_', ' ')}") as bar:
            for result in results:
                done.append(result)
                bar.update(sizes.popleft())
        return done

    def __getstate__(self) -> dict:
        # A Dask client stays with the caller, never with the copies sent to workers.
        return {**self.__dict__, "client": None}

    # ------------------------------------------------------------------ windows

    def choose_window(self, dataset: DatasetInfo) -> WindowSpec:
        """The window to train on ``dataset`` with: what the spec leaves open
        (channels, for some methods the length or the rate) chosen from the dataset's
        train and val records. Sets ``window`` and returns it."""
        self.window.require_channels(dataset)
        self.window = self.window.for_dataset(dataset, partial=self.ANY_CHANNELS)
        return self.window

    def window_for(self, dataset: DatasetInfo) -> WindowSpec:
        """The trained window applied to another dataset: its channels mapped to
        those the dataset has (WindowSpec.for_dataset)."""
        return self.window.for_dataset(dataset, partial=self.ANY_CHANNELS)

    # ------------------------------------------------------------------ estimator

    def fit(self, X, y: np.ndarray, meta: pd.DataFrame,
            validation: tuple | None = None) -> "Method":
        """Fit on windows with their labels, then set the alarm on the healthy
        validation windows (:meth:`calibrate`).

        Parameters
        ----------
        X : ndarray of shape (n, c, length), or WindowArray
            The windows (float32; a WindowArray is read block by block).
        y : ndarray of shape (n,)
            Their labels, indices into ``datagen.dataset.CLASSES``.
        meta : pandas.DataFrame
            One row per window: its input columns (``windows.INPUT_COLUMNS``: rates,
            record index, speeds, the machine's bearings) and the truth columns the
            class names in ``FIT_LABELS``.
        validation : tuple (X_val, y_val, meta_val), optional
            The windows choices are made on (thresholds, epochs; some methods need
            it) and the alarm is set on (its healthy ones; without: no alarm).

        Returns
        -------
        Method
            self, with the fitted attributes (ending in ``_``; ``alarm_`` the
            :class:`~.alarm.Alarm` or None) and ``fit_summary_`` (a JSON-ready dict of
            what it chose) set.
        """
        self.alarm_ = None
        present = np.unique(np.asarray(y))
        if len(present) == 1:
            warnings.warn(f"{self.name}: the training windows hold one class only "
                          f"({CLASSES[int(present[0])]}); the method learns nothing of the "
                          "others", DiagnosticsWarning, stacklevel=2)
        self._fit(X, y, meta, validation)
        if validation is not None:
            X_val, y_val, meta_val = validation
            if isinstance(X_val, WindowArray):
                X_val = X_val.restricted()
            self.calibrate(X_val, y_val, inputs_of(meta_val))
        return self

    def _fit(self, X, y: np.ndarray, meta: pd.DataFrame, validation: tuple | None) -> None:
        """What :meth:`fit` learns besides the alarm (its parameters: fit's)."""
        raise NotImplementedError

    def _decide(self, X: np.ndarray, meta: pd.DataFrame
                ) -> tuple[np.ndarray, pd.DataFrame | None]:
        """Class scores (k, n_classes) of in-memory windows X (k, c, length), and
        extra per-window columns (k rows) or None."""
        raise NotImplementedError

    def decide(self, X, meta: pd.DataFrame, block_samples: int | None = BLOCK_SAMPLES
               ) -> tuple[np.ndarray, pd.DataFrame]:
        """Class scores and the method's extra columns of windows, block by block.

        Parameters
        ----------
        X : ndarray of shape (n, c, length), or WindowArray
            The windows, as the method was trained on them.
        meta : pandas.DataFrame
            One row per window, its input columns.
        block_samples : int, optional
            About this many samples a block (None: all in one); blocks run in worker
            processes or on Dask for a method that shares them out (set_execution).

        Returns
        -------
        scores : ndarray of shape (n, len(CLASSES))
            Higher is more of that class.
        extra : pandas.DataFrame
            Per-window columns (n rows): at least ``faulty_score``
            (:meth:`faulty_score`), and the method's own (the envelope's estimated
            fault frequency and the bearings it located the fault on).
        """
        scores, extras = [], []
        for got, extra in self.map_blocks("_decide", X, meta, block_samples):
            scores.append(got)
            extras.append(extra if extra is not None else pd.DataFrame(index=range(len(got))))
        scores = np.concatenate(scores) if scores else np.zeros((0, len(CLASSES)))
        extra = pd.concat(extras, ignore_index=True) if extras else pd.DataFrame()
        return scores, self.with_faulty_score(scores, extra)

    def with_faulty_score(self, scores: np.ndarray, extra: pd.DataFrame) -> pd.DataFrame:
        """extra (n rows) with its ``faulty_score`` column (:meth:`faulty_score`) set."""
        extra[FAULTY_SCORE] = self.faulty_score(scores)
        return extra

    @staticmethod
    def evidence(scores: np.ndarray) -> np.ndarray:
        """(n, K) each fault class's evidence (FAULTS order) from class scores (n,
        len(CLASSES)): its score over the normal one's. A method whose scores hold
        each class's evidence otherwise says so by overriding this."""
        return scores[:, FAULTS] - scores[:, [NORMAL]]

    def faulty_score(self, scores: np.ndarray) -> np.ndarray:
        """(n,) how faulty windows look from their class scores: with an alarm, the
        largest exceedance of a fault class's evidence over its threshold (> 0: an
        alarm), else the largest evidence."""
        evidence = self.evidence(scores)
        alarm = getattr(self, "alarm_", None)
        return (alarm.exceedance(evidence) if alarm is not None else evidence).max(axis=1)

    def labels_of(self, scores: np.ndarray, extra: pd.DataFrame | None = None) -> np.ndarray:
        """(n,) labels (indices into CLASSES) of decided windows: without an alarm the
        largest score; with one, normal unless a fault class's evidence exceeds its
        threshold, else the likeliest (largest score) of the classes that do: the
        alarm, set on healthy windows, says whether; the classifier, fitted on labelled
        faults, says which."""
        alarm = getattr(self, "alarm_", None)
        if alarm is None:
            return scores.argmax(axis=1).astype(np.int64)
        over = alarm.exceedance(self.evidence(scores)) > 0
        named = np.asarray(FAULTS)[np.where(over, scores[:, FAULTS], -np.inf).argmax(axis=1)]
        return np.where(over.any(axis=1), named, NORMAL).astype(np.int64)

    def calibrate(self, X, y: np.ndarray, meta: pd.DataFrame) -> "Method":
        """Set the alarm (``alarm_``, :func:`.alarm.calibrate`) on the healthy windows
        among X (labels y, meta their input columns): None without a rate or without
        healthy windows. Returns self."""
        self.alarm_ = None
        healthy = np.asarray(y) == NORMAL
        if self.false_alarm_rate is None or not healthy.any():
            return self
        scores, _ = self.decide(X, meta)
        evidence = np.nan_to_num(self.evidence(scores[healthy]), nan=-np.inf)
        self.alarm_ = calibrate_alarm(evidence, [CLASSES[i] for i in FAULTS],
                                      self.false_alarm_rate, self.false_alarm_delta)
        self.fit_summary_ = {**getattr(self, "fit_summary_", {}),
                             "alarm": self.alarm_.to_dict()}
        return self

    def decision_function(self, X, meta: pd.DataFrame) -> np.ndarray:
        """Class scores of windows X (see :meth:`decide`).

        Returns
        -------
        ndarray of shape (n, len(CLASSES))
            Higher is more of that class.
        """
        return self.decide(X, meta)[0]

    def predict(self, X, meta: pd.DataFrame) -> np.ndarray:
        """Predicted labels of windows X (:meth:`labels_of`): normal where the faulty
        score is below the calibrated alarm threshold, else the likeliest fault.

        Returns
        -------
        ndarray of shape (n,), int64
            Indices into ``datagen.dataset.CLASSES``.
        """
        return self.labels_of(*self.decide(X, meta))

    # ------------------------------------------------------------------ persistence

    def adapt(self, X, meta: pd.DataFrame) -> "Method":
        """Adjust the fitted method to a target machine from its windows alone.

        Parameters
        ----------
        X : ndarray of shape (n, c, length), or WindowArray
            The target machine's windows; no label is read.
        meta : pandas.DataFrame
            One row per window, its input columns.

        Returns
        -------
        Method
            self, adapted.

        Raises
        ------
        MethodError
            A method with nothing to adjust without labels (all but the CNN).
        """
        raise MethodError(f"{self.name}: has nothing to adapt without labels (the cnn "
                          "re-estimates its batch-norm statistics)")

    def fitted_state(self) -> dict[str, Any]:
        """The JSON-ready part of what fit learned (saved in method.json)."""
        return {}

    def load_state(self, state: dict[str, Any], rundir: Path) -> None:
        """Restore what fit learned from ``state`` and the method's files in rundir;
        MethodError naming the file for anything missing or damaged."""

    def save_files(self, rundir: Path) -> None:
        """Write the method's own files (a fitted model) into rundir."""

    def run_files(self) -> tuple[str, ...]:
        """The names of the files save_files writes and load_state reads: each must be
        listed, with its sha256, in a run folder's method.json."""
        return ()

    def save(self, rundir: str | Path, trained_on: dict) -> Path:
        """Write the run folder: the method's files, then method.json (atomically).

        Parameters
        ----------
        rundir : str or Path
            The run folder (created if missing).
        trained_on : dict
            What the method was trained on (method.json's ``trained_on``).

        Returns
        -------
        Path
            The run folder, which :func:`diagnostics.methods.load_method` reads back.
        """
        rundir = Path(rundir)
        rundir.mkdir(parents=True, exist_ok=True)
        self.save_files(rundir)
        info = {"method": self.name, "version": METHOD_VERSION, "window": self.window.to_dict(),
                "params": self.params, "fitted": self.fitted_state(), "classes": list(CLASSES),
                "alarm": None if self.alarm_ is None else self.alarm_.to_dict(),
                "trained_on": trained_on,
                FILES: file_digests(rundir)}
        write_atomic(rundir / METHOD_FILE,
                     (json.dumps(info, indent=2, default=_json_default) + "\n").encode())
        return rundir


def _flattened(table: dict, prefix: str) -> dict[str, Any]:
    """{prefix__key: value} of a nested table, tables within it flattened too."""
    out = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out.update(_flattened(value, f"{prefix}__{key}"))
        else:
            out[f"{prefix}__{key}"] = value
    return out


def _call_block(method: "Method", job: tuple) -> Any:
    name, block, rows = job
    return getattr(method, name)(block, rows)


def _read_and_call(shared: tuple, job: tuple) -> Any:
    """A worker's block: records first:end read from the shards, then the method's call."""
    method, windows = shared
    name, (first, end), rows = job
    return getattr(method, name)(windows.read_records(first, end), rows)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


def balanced_weights(y: np.ndarray, meta: pd.DataFrame) -> list[float]:
    """Per-class weights (CLASSES order) inverse to the count of records of each class
    among the windows' records (meta's record_index), averaging 1 over the records; a
    class absent gets 1."""
    labels = pd.Series(y).groupby(meta["record_index"].to_numpy()).first()
    counts = labels.value_counts()
    total, present = counts.sum(), len(counts)
    return [float(total / (present * counts[i])) if i in counts else 1.0
            for i in range(len(CLASSES))]
