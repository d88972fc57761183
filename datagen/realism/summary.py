"""Two-sample measures of one statistic, or of all of them, between simulated and
measured windows: quantiles, coverage, a statistic's own AUC and a classifier's
out-of-fold AUC with folds grouped by recording."""
from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

QUANTILES = (1, 10, 50, 90, 99)
COVERED_BETWEEN = (1, 99)       # the simulated percentiles coverage counts between
MAX_FOLDS = 5
BINS = 255                      # the classifier's bins, as many as it takes at most
# Each split sees a fifth of the statistics, drawn anew: with two or three recordings a
# side, a model free to pick the one statistic that sets its training recordings apart
# scores the next recording by it alone (CWRU's outer-race AUC: 0.61 so, 0.97 thus).
CLASSIFIER = {"max_iter": 100, "learning_rate": 0.1, "max_leaf_nodes": 15,
              "min_samples_leaf": 5, "max_features": 0.2}


def side_summary(values: np.ndarray) -> dict:
    """{"n": finite values, "nan": the others, "p1" ... "p99"} (None where n is 0)."""
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    out = {"n": int(finite.size), "nan": int(values.size - finite.size)}
    quantiles = np.percentile(finite, QUANTILES) if finite.size else [None] * len(QUANTILES)
    out.update({f"p{q}": None if v is None else float(v) for q, v in zip(QUANTILES, quantiles)})
    return out


def _finite(values) -> np.ndarray:
    """The finite values of an array, flat (float)."""
    values = np.asarray(values, dtype=float).ravel()
    return values[np.isfinite(values)]


def coverage(simulated: np.ndarray, measured: np.ndarray) -> float:
    """The share of the finite measured values within the simulated p1-p99 (NaN where
    either side has none)."""
    sim, meas = _finite(simulated), _finite(measured)
    if not (sim.size and meas.size):
        return float("nan")
    low, high = np.percentile(sim, COVERED_BETWEEN)
    return float(np.mean((meas >= low) & (meas <= high)))


def statistic_auc(simulated: np.ndarray, measured: np.ndarray) -> float:
    """P(a measured value > a simulated one) + P(equal) / 2 over the finite values
    (the Mann-Whitney AUC; NaN where either side has none)."""
    sim, meas = _finite(simulated), _finite(measured)
    if not (sim.size and meas.size):
        return float("nan")
    ranks = pd.Series(np.concatenate([sim, meas])).rank().to_numpy()[sim.size:]
    return float((ranks.sum() - meas.size * (meas.size + 1) / 2) / (meas.size * sim.size))


def quantile_codes(train: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both tables (rows, features) coded column by column by the training rows'
    quantiles, at most BINS levels, NaN kept: the bins the classifier would use
    without sample weights, made here, so that it never computes weighted ones (one
    weighted percentile per bin and feature, seconds a fit in scikit-learn 1.9); a
    tree's splits are the same on the codes as on the values."""
    coded = []
    for X in (train, test):
        coded.append(np.full(X.shape, np.nan))
    for j in range(train.shape[1]):
        values = train[:, j][np.isfinite(train[:, j])]
        edges = (np.unique(np.percentile(values, np.linspace(0, 100, BINS + 1)[1:-1]))
                 if values.size else np.zeros(0))
        for X, out in zip((train, test), coded):
            known = np.isfinite(X[:, j])
            out[known, j] = np.searchsorted(edges, X[known, j])
    return coded[0], coded[1]


def classifier_auc(simulated: pd.DataFrame, measured: pd.DataFrame, groups_sim: Sequence,
                   groups_meas: Sequence, seed: int = 0) -> dict:
    """The out-of-fold AUC of a HistGradientBoostingClassifier telling measured windows
    (rows of ``measured``) from simulated ones, folds grouped by recording.

    Returns
    -------
    dict
        ``auc`` (None where it cannot be had), ``folds``, ``windows_scored`` and, where
        there is no AUC, ``note`` saying why.
    """
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.metrics import roc_auc_score
    from sklearn.model_selection import StratifiedGroupKFold
    from sklearn.utils.class_weight import compute_sample_weight
    from threadpoolctl import threadpool_limits

    groups = np.concatenate([np.asarray(groups_sim, dtype=str), np.asarray(groups_meas, dtype=str)])
    counts = (len(set(groups_sim)), len(set(groups_meas)))
    folds = min(MAX_FOLDS, *counts)
    if folds < 2:
        return {"auc": None, "folds": 0, "windows_scored": 0,
                "note": f"needs 2 recordings on each side; simulated {counts[0]}, "
                        f"measured {counts[1]}"}
    X = pd.concat([simulated, measured], ignore_index=True).to_numpy(dtype=float)
    y = np.r_[np.zeros(len(simulated), int), np.ones(len(measured), int)]
    scores = np.full(len(y), np.nan)
    splitter = StratifiedGroupKFold(n_splits=folds, shuffle=True, random_state=seed)
    # One thread: on a few hundred windows, OpenMP's threads cost more than they give.
    with threadpool_limits(1):
        for train, test in splitter.split(X, y, groups):
            if len(np.unique(y[train])) < 2:        # a fold without one side: unscored
                continue
            X_train, X_test = quantile_codes(X[train], X[test])
            model = HistGradientBoostingClassifier(**CLASSIFIER, random_state=seed)
            model.fit(X_train, y[train],
                      sample_weight=compute_sample_weight("balanced", y[train]))
            scores[test] = model.predict_proba(X_test)[:, 1]
    scored = np.isfinite(scores)
    if len(np.unique(y[scored])) < 2:
        return {"auc": None, "folds": folds, "windows_scored": int(scored.sum()),
                "note": "no fold scored windows of both sides"}
    return {"auc": float(roc_auc_score(y[scored], scores[scored])), "folds": folds,
            "windows_scored": int(scored.sum())}
