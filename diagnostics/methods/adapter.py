"""A registered method as a scikit-learn classifier of one table, for ``Pipeline``,
``cross_val_score`` and the model-selection tools, which pass X and y only.

A method's ``fit(X, y, meta, validation)`` needs each window's input columns (meta)
and validation windows to set its alarm on; :func:`window_table` puts the windows and
their meta into one DataFrame (a row a window, the window in column ``window``) that
scikit-learn slices as it slices any X, and :class:`WindowClassifier` holds out a share
of the training records as its validation windows::

    from sklearn.model_selection import cross_val_score
    table = window_table(X, meta)                    # X (n, c, length), meta (n rows)
    cross_val_score(WindowClassifier(make_method("features-rf")), table, y, cv=3)
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClassifierMixin, clone

from datagen.dataset import CLASSES

from .base import Method

WINDOW = "window"


def window_table(X, meta: pd.DataFrame) -> pd.DataFrame:
    """One row per window: meta's columns and ``window``, the window (c, length).

    Parameters
    ----------
    X : ndarray of shape (n, c, length), or WindowArray
        The windows (read whole).
    meta : pandas.DataFrame
        Their input columns, n rows.

    Returns
    -------
    pandas.DataFrame
        n rows, meta's columns and ``window``.
    """
    windows = np.asarray(X)
    return meta.reset_index(drop=True).assign(**{WINDOW: list(windows)})


def _unpack(table: pd.DataFrame) -> tuple[np.ndarray, pd.DataFrame]:
    return (np.stack(table[WINDOW].to_list()),
            table.drop(columns=[WINDOW]).reset_index(drop=True))


class WindowClassifier(ClassifierMixin, BaseEstimator):
    """A method (``method``, cloned at fit) fitted on a :func:`window_table`.

    Parameters
    ----------
    method : Method
        The unfitted method; its parameters are reachable as ``method__<name>``.
    validation_size : float
        Share of the training records (by ``record_index``, seeded by the method's
        seed) held out as its validation windows: the alarm is set on their healthy
        windows; 0: no validation, no alarm.

    Attributes
    ----------
    method_ : Method
        The fitted copy.
    classes_ : ndarray
        Indices into ``datagen.dataset.CLASSES``.
    """

    def __init__(self, method: Method | None = None, validation_size: float = 0.25):
        self.method = method
        self.validation_size = validation_size

    def fit(self, X: pd.DataFrame, y) -> "WindowClassifier":
        """Fit the method on the table's windows, a share of its records held out.

        Returns
        -------
        WindowClassifier
            self.
        """
        windows, meta = _unpack(X)
        y = np.asarray(y)
        method = clone(self.method)
        records = meta["record_index"].to_numpy()
        held = np.zeros(len(y), dtype=bool)
        if self.validation_size:
            unique = np.unique(records)
            rng = np.random.default_rng(method.seed)
            chosen = rng.choice(unique, size=max(1, round(self.validation_size * len(unique))),
                                replace=False)
            held = np.isin(records, chosen)
        validation = (windows[held], y[held], meta[held].reset_index(drop=True)) \
            if held.any() else None
        self.method_ = method.fit(windows[~held], y[~held],
                                  meta[~held].reset_index(drop=True), validation=validation)
        self.classes_ = np.arange(len(CLASSES))
        return self

    def decision_function(self, X: pd.DataFrame) -> np.ndarray:
        """Class scores (n, len(CLASSES)) of the table's windows."""
        return self.method_.decision_function(*_unpack(X))

    def predict(self, X: pd.DataFrame) -> np.ndarray:
        """Labels (n,) of the table's windows, the method's alarm deciding."""
        return self.method_.predict(*_unpack(X))
