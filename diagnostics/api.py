"""The diagnostics from Python: train a method on a dataset, evaluate it on a split,
predict per record. The command line (:mod:`diagnostics.cli`) is a thin layer on
these functions.

    import diagnostics
    method = diagnostics.train("data/quick", "envelope", out="data/runs/envelope")
    report = diagnostics.evaluate("data/runs/envelope", "data/quick", split="test")
    records = diagnostics.predict(method, "data/quick", split="test")
"""
from __future__ import annotations

from pathlib import Path
import shutil
import sys
import time

import pandas as pd

from datagen.dataset import DatasetInfo, folder_lock, open_dataset

from .errors import ArgumentError, MethodError
from .evaluation.split_report import (EVALUATION_FILE, Predictions, evaluation_report, predict_split,
                         record_predictions, write_evaluation)
from .methods import METHOD_FILE, Method, load_method, make_method
from .representations.windows import WindowSpec, inputs_of, load_windows


def _dataset(dataset: str | Path | DatasetInfo) -> DatasetInfo:
    return dataset if isinstance(dataset, DatasetInfo) else open_dataset(dataset)


def _method(run: str | Path | Method, workers: int | None, client, progress: bool) -> Method:
    method = run if isinstance(run, Method) else load_method(run)
    if workers is not None or client is not None:
        method.set_execution(workers, client)
    return method.show_progress(progress)


def _swap_names(rundir: Path) -> tuple[Path, Path]:
    """Where :func:`save_run` stages a new run and retires the old one."""
    return rundir.with_name(f".{rundir.name}.new"), rundir.with_name(f".{rundir.name}.old")


def _remove(path: Path) -> None:
    """Remove what lies at ``path``: a folder with what it holds, or a file or a link
    (never what the link points to)."""
    if path.is_symlink() or path.is_file():
        path.unlink()
    elif path.is_dir():
        shutil.rmtree(path)


def check_rundir(rundir: Path, overwrite: bool) -> None:
    """Refuse a run folder that training may not replace (it replaces it only once
    the new run is saved, :func:`save_run`). A run retired by a swap that was killed
    half-way is put back first."""
    if Path.cwd().resolve().is_relative_to(rundir.resolve()):
        raise ArgumentError(f"--out {rundir}: the current folder or one above it; train into "
                            "another folder")
    retired = _swap_names(rundir)[1]
    if retired.is_dir() and not rundir.exists():
        retired.rename(rundir)
        print(f"{rundir}: restored from {retired.name}, left by an interrupted training",
              file=sys.stderr)
    if rundir.exists() and not rundir.is_dir():
        raise MethodError(f"{rundir}: a file, not a run folder")
    if rundir.exists() and any(rundir.iterdir()):
        if not overwrite:
            raise MethodError(f"{rundir}: not empty; pass --overwrite to replace it")
        if not (rundir / METHOD_FILE).is_file():
            raise MethodError(f"{rundir}: not empty and not a run folder; not overwriting it")


def save_run(method: Method, rundir: Path, trained_on: dict) -> None:
    """Save the trained method beside rundir, then swap it in: a run that fails or is
    killed before this point leaves the old run folder as it was."""
    staged, retired = _swap_names(rundir)
    for leftover in (staged, retired):
        _remove(leftover)
    try:
        staged.mkdir()              # a new folder: nothing in it is a link to follow
        method.save(staged, trained_on)
    except BaseException:
        shutil.rmtree(staged, ignore_errors=True)
        raise
    if rundir.exists():
        rundir.rename(retired)
    staged.rename(rundir)
    shutil.rmtree(retired, ignore_errors=True)


def train(dataset: str | Path | DatasetInfo, method: str | Method,
          out: str | Path | None = None, *, window: WindowSpec | None = None,
          overwrite: bool = False, workers: int | None = None, client=None,
          progress: bool = True, **params) -> Method:
    """Fit a method on a dataset's train split, choosing on its val split.

    The method first chooses what its window leaves open from the dataset
    (:meth:`Method.choose_window`: channels, a length, a rate), then fits on the
    train windows with the val windows as validation (thresholds, epochs).

    Parameters
    ----------
    dataset : str, Path or DatasetInfo
        A dataset folder (``datagen generate`` or ``datagen import``).
    method : str or Method
        A registered name (:data:`diagnostics.METHODS`: ``envelope``, ``features-rf``,
        ``features-linear``, ``cnn``), built with ``window`` and ``params``; or a
        method built already.
    out : str or Path, optional
        The run folder to write (method.json and the model); None: nothing written.
    window : WindowSpec, optional
        The windows to cut (default: the method's own).
    overwrite : bool
        Replace an earlier run in ``out``, only once the new one is saved.
    workers : int, optional
        Local processes that score the blocks of windows of a method that shares them
        out (default: every core).
    client : distributed.Client, optional
        A Dask client to score them on instead.
    progress : bool
        Progress bars on stderr: a CNN's epochs, the others' blocks of windows.
    **params
        The method's parameters (its ``PARAMS``), e.g. ``seed=1``.

    Returns
    -------
    Method
        The fitted method; ``trained_on_`` says what it was trained on and how long it
        took, ``fit_summary_`` what it chose.

    Raises
    ------
    ArgumentError
        An unknown method or parameter, a bad value (one line naming it).
    MethodError
        A run folder that may not be written, a dataset its window cannot read.
    DatasetError
        A missing or damaged dataset.
    """
    data = _dataset(dataset)
    if isinstance(method, Method):
        if window is not None or params:
            raise ArgumentError("train: pass window and parameters to the method, not to "
                                "train, when giving a built method")
    else:
        method = make_method(method, window, **params)
    method = _method(method, workers, client, progress)
    if out is None:
        return _fit(data, method)
    rundir = Path(out)
    with folder_lock(rundir, "trained into"):
        check_rundir(rundir, overwrite)
        _fit(data, method)
        save_run(method, rundir, method.trained_on_)
    return method


def _fit(data: DatasetInfo, method: Method) -> Method:
    """Choose the window, fit on train with val as validation, note what it took."""
    start = time.perf_counter()
    spec = method.choose_window(data)
    labels = method.fit_labels()

    def windows(split: str) -> tuple:
        X, y, meta = load_windows(data, split, spec)
        return X.restricted(labels), y, inputs_of(with_run_columns(data, meta, labels), labels)

    method.fit(*windows("train"), validation=windows("val"))
    seconds = time.perf_counter() - start
    method.trained_on_ = {"dataset": str(data.root.resolve()),
                          "dataset_name": (data.manifest or {}).get("config", {}).get("name"),
                          "train_seconds": round(seconds, 2), **method.fit_summary_}
    return method


def with_run_columns(data: DatasetInfo, meta: pd.DataFrame, names: tuple[str, ...]
                     ) -> pd.DataFrame:
    """meta with the columns of ``names`` that runs.parquet holds and meta does not
    (a generated run's fault_contribution_db), by run_id; NaN for a run without them."""
    missing = [name for name in names if name not in meta]
    if not missing:
        return meta
    runs = data.runs()
    found = [name for name in missing if name in runs]
    if not found:
        return meta
    return meta.merge(runs[["run_id", *found]], on="run_id", how="left")


def adapt(run: str | Path, dataset: str | Path | DatasetInfo, out: str | Path, *,
          split: str | None = None, overwrite: bool = False) -> Method:
    """Adapt a trained run to the machine of ``dataset`` from its windows alone, no
    label read (the CNN re-estimates its batch-norm statistics), and save it as a new
    run folder.

    Parameters
    ----------
    run : str or Path
        The trained run folder (left as it is).
    dataset : str, Path or DatasetInfo
        The target machine's dataset.
    out : str or Path
        The adapted run folder.
    split : {"train", "val", "test"}, optional
        Adapt on the windows of one split only (default: all).
    overwrite : bool
        Replace an earlier run in ``out``.

    Returns
    -------
    Method
        The adapted method; its ``trained_on_`` gains ``adapted_on`` (the dataset,
        split, windows and the run it came from), which every evaluation of it reports.

    Raises
    ------
    MethodError
        A method with nothing to adapt without labels (all but the CNN), a run folder
        that is missing, damaged or may not be written.
    """
    method, data = load_method(run), _dataset(dataset)
    rundir = Path(out)
    with folder_lock(rundir, "adapted into"):
        check_rundir(rundir, overwrite)
        X, _, meta = load_windows(data, split, method.window_for(data))
        method.adapt(X.restricted(), inputs_of(meta))
        method.trained_on_ = {**method.trained_on_, "adapted_on": {
            "dataset": str(data.root.resolve()), "split": split, "windows": len(X),
            "from_run": str(Path(run).resolve())}}
        save_run(method, rundir, method.trained_on_)
    return method


def predictions(run: str | Path | Method, dataset: str | Path | DatasetInfo,
                split: str = "test", *, workers: int | None = None,
                client=None, progress: bool = True) -> Predictions:
    """Per-window predictions of a trained method on a split, block by block.

    Parameters
    ----------
    run : str, Path or Method
        A trained run folder, or a fitted method.
    dataset : str, Path or DatasetInfo
        The dataset to score (its windows are cut as the method was trained).
    split : {"train", "val", "test"}
        The split (default test).
    workers, client
        Where the blocks are scored (see :func:`train`).
    progress : bool
        A progress bar over the windows on stderr.

    Returns
    -------
    Predictions
        ``y_true``, ``y_pred`` and ``scores`` (n, len(CLASSES)) per window, their
        ``meta``, the channels read, the method's extra columns and how many records
        were too short for a window.
    """
    return predict_split(_method(run, workers, client, progress), _dataset(dataset), split)


def evaluate(run: str | Path | Method, dataset: str | Path | DatasetInfo, split: str = "test",
             out: str | Path | None = None, *, workers: int | None = None,
             client=None, progress: bool = True) -> dict:
    """Every figure of a trained method on a split, against the dataset's truth.

    Parameters
    ----------
    run : str, Path or Method
        A trained run folder, or a fitted method.
    dataset : str, Path or DatasetInfo
        The dataset to evaluate on.
    split : {"train", "val", "test"}
        The split (default test).
    out : str or Path, optional
        A folder to write metrics.json, metrics.csv and predictions.csv into.
    workers, client
        Where the blocks are scored (see :func:`train`).
    progress : bool
        A progress bar over the windows on stderr.

    Returns
    -------
    dict
        metrics.json's content: ``windows`` and ``records`` (accuracy, macro-F1,
        per-class recall, confusion matrix, ROC-AUC, each overall and by SNR, speed,
        severity and location), ``alarms`` (inner-race recall, false alarms on normal
        windows), ``detection_limits``, and what the method adds (the envelope's
        ``bpfi`` findings; on a measured dataset, ``recordings``).
    """
    method, data = _method(run, workers, client, progress), _dataset(dataset)
    rundir = None if isinstance(run, Method) else Path(run)
    if out is None:
        return evaluation_report(method, predict_split(method, data, split), data, split, rundir)
    with folder_lock(out):
        pred = predict_split(method, data, split)
        report = evaluation_report(method, pred, data, split, rundir)
        write_evaluation(report, pred, Path(out))
    return report


def predict(run: str | Path | Method, dataset: str | Path | DatasetInfo,
            split: str = "test", *, workers: int | None = None, client=None,
            progress: bool = True) -> pd.DataFrame:
    """Per-record predictions of a trained method on a split.

    Parameters
    ----------
    run, dataset, split, workers, client, progress
        As for :func:`predictions`.

    Returns
    -------
    pandas.DataFrame
        One row per record: its id, run, split, fault, speed, SNR and window count,
        ``true`` and ``predicted`` (the majority vote of its windows) and their mean
        class scores (``score_<class>``).
    """
    return record_predictions(predictions(run, dataset, split, workers=workers,
                                          client=client, progress=progress))


__all__ = ["EVALUATION_FILE", "adapt", "evaluate", "predict", "predictions", "save_run", "train"]
