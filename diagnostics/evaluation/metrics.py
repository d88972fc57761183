"""Evaluation metrics of a classifier, overall and broken down by operating condition.

Inputs are plain arrays: true labels (n,), predicted labels (n,) and class scores
(n, n_classes) as indices into CLASSES, and a metadata DataFrame with one row per
sample (the meta of :func:`diagnostics.representations.windows.load_windows`). Outputs
are dicts of floats, ints, strings and lists (NaN where a metric is undefined; :func:`jsonable`
turns non-finite floats into what JSON can hold) and DataFrames ready for CSV.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import pandas as pd
from sklearn.metrics import confusion_matrix, f1_score, roc_auc_score

from datagen.dataset import CLASSES

FACTORS = {"snr": "snr_db", "speed": "hp_speed_hz", "severity": "fault_width_mm",
           "location": "fault_location"}
HEALTHY_GROUP = "healthy"      # the location group of normal records
MISSING_GROUP = "n/a"          # the group of rows whose factor is NaN
RECORD_METHODS = ("vote", "mean")
POSITIVE_CLASS = "inner"


def _check(y_true, y_pred, scores, classes: Sequence[str]):
    y_true = np.asarray(y_true, dtype=np.int64)
    y_pred = np.asarray(y_pred, dtype=np.int64)
    if y_true.ndim != 1 or y_true.shape != y_pred.shape:
        raise ValueError(f"labels {y_true.shape} and predictions {y_pred.shape}: expected two "
                         "(n,) arrays")
    for name, labels in (("labels", y_true), ("predictions", y_pred)):
        if labels.size and (labels.min() < 0 or labels.max() >= len(classes)):
            raise ValueError(f"{name}: expected indices in [0, {len(classes) - 1}]")
    if scores is not None:
        scores = np.asarray(scores, dtype=np.float64)
        if scores.shape != (len(y_true), len(classes)):
            raise ValueError(f"scores {scores.shape}: expected ({len(y_true)}, {len(classes)})")
    return y_true, y_pred, scores


def inner_vs_rest_auc(y_true, scores, classes: Sequence[str] = CLASSES) -> float:
    """ROC-AUC of the inner-race score against every other class; NaN when only one
    side (inner or rest) is present."""
    positive = np.asarray(y_true) == list(classes).index(POSITIVE_CLASS)
    if positive.all() or not positive.any():
        return math.nan
    return float(roc_auc_score(positive, np.asarray(scores)[:, list(classes).index(POSITIVE_CLASS)]))


def summary(y_true, y_pred, scores=None, classes: Sequence[str] = CLASSES) -> dict[str, Any]:
    """n, accuracy, macro_f1 (over the classes present in labels or predictions),
    recall per class (NaN for a class absent from the labels), the confusion matrix
    (rows: true, columns: predicted, every class) and auc_inner_vs_rest (NaN without
    scores or with one side only)."""
    y_true, y_pred, scores = _check(y_true, y_pred, scores, classes)
    n = len(y_true)
    matrix = confusion_matrix(y_true, y_pred, labels=range(len(classes))) if n else \
        np.zeros((len(classes), len(classes)), dtype=np.int64)
    support = matrix.sum(axis=1)
    recall = {name: float(matrix[i, i] / support[i]) if support[i] else math.nan
              for i, name in enumerate(classes)}
    return {
        "n": int(n),
        "accuracy": float(np.mean(y_true == y_pred)) if n else math.nan,
        "macro_f1": float(f1_score(y_true, y_pred, average="macro", zero_division=0)) if n
        else math.nan,
        "recall": recall,
        "confusion_matrix": matrix.tolist(),
        "auc_inner_vs_rest": math.nan if scores is None or not n
        else inner_vs_rest_auc(y_true, scores, classes),
    }


MAX_SPEED_LEVELS = 12   # up to this many distinct speeds, each is its own group


def speed_bins(speeds: np.ndarray, bins: int | Sequence[float] | None = None) -> pd.Series:
    """The speed group of each of speeds (Hz): with ``bins`` None, ``N Hz`` for each
    distinct speed when there are at most MAX_SPEED_LEVELS of them (else 4 bins);
    an integer: that many equal-width bins ``[low, high) Hz`` over the range (the
    last ``[low, high] Hz``); or explicit ascending edges (outside them: ``outside``)."""
    speeds = np.asarray(speeds, dtype=float)
    if bins is None:
        levels = np.unique(speeds.round(6))
        if levels.size <= MAX_SPEED_LEVELS:
            return pd.Series([f"{v:g} Hz" for v in speeds.round(6)], dtype=object)
        bins = 4
    if isinstance(bins, (int, np.integer)):
        if bins < 1:
            raise ValueError(f"speed bins = {bins!r}: expected >= 1 or a list of edges")
        low, high = float(np.min(speeds)), float(np.max(speeds))
        edges = np.linspace(low, high if high > low else low + 1.0, bins + 1)
    else:
        edges = np.asarray(bins, dtype=float)
        if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0):
            raise ValueError(f"speed bins = {list(bins)!r}: expected ascending edges")
    index = np.clip(np.searchsorted(edges, speeds, side="right") - 1, 0, len(edges) - 2)
    index[speeds == edges[-1]] = len(edges) - 2
    outside = (speeds < edges[0]) | (speeds > edges[-1])
    labels = np.array([f"[{a:g}, {b:g}{']' if k == len(edges) - 2 else ')'} Hz"
                       for k, (a, b) in enumerate(zip(edges[:-1], edges[1:]))], dtype=object)
    out = labels[index]
    out[outside] = "outside"
    return pd.Series(out)


def _groups(meta: pd.DataFrame, factor: str, bins: int | Sequence[float] | None
            ) -> tuple[pd.Series, list]:
    """The group of every row and the groups in report order."""
    column = FACTORS.get(factor, factor)
    if column not in meta:
        raise ValueError(f"breakdown by {factor!r}: meta has no column {column!r}")
    if factor == "speed":
        groups = speed_bins(meta[column].to_numpy(), bins)
        return groups, list(dict.fromkeys(sorted(groups, key=speed_group_hz)))
    values = meta[column].reset_index(drop=True)
    if factor == "location" and "fault_type" in meta:
        # A healthy record names a bearing only so that it has one; it is no location.
        healthy = (meta["fault_type"] == "normal").to_numpy()
        values = values.astype(object).where(~healthy, HEALTHY_GROUP)
    if pd.api.types.is_float_dtype(values):
        values = values.round(6)
    if values.isna().any():
        values = values.astype(object).where(values.notna(), MISSING_GROUP)
    return values, sorted(values.unique(), key=lambda v: (isinstance(v, str), v))


def speed_group_hz(label: str) -> tuple[float, float]:
    """(low, high) speeds (Hz) of a speed_bins label: a bin's edges, or the speed
    twice; ``outside``: (inf, inf)."""
    if label == "outside":
        return math.inf, math.inf
    if label.startswith("["):
        low, high = label[1:label.index("Hz")].strip(" )]").split(",")
        return float(low), float(high)
    return float(label.split()[0]), float(label.split()[0])


def breakdown(y_true, y_pred, scores, meta: pd.DataFrame, by: str,
              classes: Sequence[str] = CLASSES, bins: int | Sequence[float] | None = None
              ) -> pd.DataFrame:
    """One row per value of a factor: ``snr`` (snr_db), ``speed`` (hp_speed_hz, grouped
    by :func:`speed_bins`), ``severity`` (fault_width_mm), ``location`` (fault_location;
    normal records in their own ``healthy`` group) or any meta column; rows whose
    factor is NaN form an ``n/a`` group. Columns: group, n, accuracy, macro_f1,
    recall_<class>, auc_inner_vs_rest."""
    y_true, y_pred, scores = _check(y_true, y_pred, scores, classes)
    if len(meta) != len(y_true):
        raise ValueError(f"meta has {len(meta)} rows for {len(y_true)} labels")
    groups, order = _groups(meta, by, bins)
    rows = []
    for value in order:
        mask = (groups == value).to_numpy()
        stats = summary(y_true[mask], y_pred[mask], None if scores is None else scores[mask],
                        classes)
        rows.append({"group": value, "n": stats["n"], "accuracy": stats["accuracy"],
                     "macro_f1": stats["macro_f1"],
                     **{f"recall_{name}": r for name, r in stats["recall"].items()},
                     "auc_inner_vs_rest": stats["auc_inner_vs_rest"]})
    return pd.DataFrame(rows)


def aggregate_records(y_true, y_pred, scores, meta: pd.DataFrame, method: str = "vote",
                      key: str = "record_id", classes: Sequence[str] = CLASSES):
    """Window-level results to one per record (grouped by meta[key], in first-seen order).

    method ``vote``: the most frequent predicted label (ties to the highest mean
    score among the tied); ``mean``: the argmax of the mean scores. Scores become the
    mean scores of the record's windows. Returns y_true, y_pred, scores (or None),
    and meta (the record's first window row plus n_windows).
    """
    if method not in RECORD_METHODS:
        raise ValueError(f"record method {method!r}: expected one of " + ", ".join(RECORD_METHODS))
    y_true, y_pred, scores = _check(y_true, y_pred, scores, classes)
    if method == "mean" and scores is None:
        raise ValueError("record method 'mean' needs scores")
    if key not in meta or len(meta) != len(y_true):
        raise ValueError(f"meta: expected a {key!r} column and {len(y_true)} rows")
    codes = pd.factorize(meta[key].reset_index(drop=True))[0]
    members = pd.Series(np.arange(len(codes))).groupby(codes, sort=True).indices
    out_true, out_pred, out_scores = [], [], []
    order = sorted(members)
    for code in order:
        rows = members[code]
        if np.any(y_true[rows] != y_true[rows[0]]):
            raise ValueError(f"record {meta[key].iloc[rows[0]]!r}: windows with different labels")
        mean = scores[rows].mean(axis=0) if scores is not None else None
        if method == "mean":
            label = int(np.argmax(mean))
        else:
            votes = np.bincount(y_pred[rows], minlength=len(classes))
            tied = np.flatnonzero(votes == votes.max())
            label = int(tied[np.argmax(mean[tied])]) if mean is not None else int(tied[0])
        out_true.append(y_true[rows[0]])
        out_pred.append(label)
        out_scores.append(mean)
    firsts = meta.iloc[[members[code][0] for code in order]].reset_index(drop=True)
    firsts["n_windows"] = [len(members[code]) for code in order]
    return (np.asarray(out_true, dtype=np.int64), np.asarray(out_pred, dtype=np.int64),
            None if scores is None else np.asarray(out_scores).reshape(-1, len(classes)),
            firsts)


def evaluate(y_true, y_pred, scores, meta: pd.DataFrame, classes: Sequence[str] = CLASSES,
             bins: int | Sequence[float] | None = None, record_method: str = "vote"
             ) -> dict[str, Any]:
    """The whole report: for ``windows`` and for ``records`` (see aggregate_records),
    ``overall`` (see summary) and ``by_<factor>`` for each FACTORS present in meta
    (lists of breakdown rows). Pass it through :func:`jsonable` before json.dump."""
    y_true, y_pred, scores = _check(y_true, y_pred, scores, classes)
    levels = {"windows": (y_true, y_pred, scores, meta.reset_index(drop=True))}
    if "record_id" in meta:
        levels["records"] = aggregate_records(y_true, y_pred, scores, meta, record_method,
                                              classes=classes)
    report: dict[str, Any] = {"classes": list(classes), "record_method": record_method}
    for level, (t, p, s, m) in levels.items():
        section = {"overall": summary(t, p, s, classes)}
        for factor, column in FACTORS.items():
            if column in m:
                section[f"by_{factor}"] = breakdown(t, p, s, m, factor, classes,
                                                    bins).to_dict("records")
        report[level] = section
    return report


def evaluation_table(report: dict[str, Any]) -> pd.DataFrame:
    """The breakdowns of an evaluate() report as one table: level, factor, group,
    n, accuracy, macro_f1, recall_<class>, auc_inner_vs_rest (the overall row has
    factor ``all``)."""
    frames = []
    for level in ("windows", "records"):
        if level not in report:
            continue
        overall = report[level]["overall"]
        frames.append(pd.DataFrame([{
            "level": level, "factor": "all", "group": "all", "n": overall["n"],
            "accuracy": overall["accuracy"], "macro_f1": overall["macro_f1"],
            **{f"recall_{k}": v for k, v in overall["recall"].items()},
            "auc_inner_vs_rest": overall["auc_inner_vs_rest"]}]))
        for factor in FACTORS:
            rows = report[level].get(f"by_{factor}")
            if rows:
                frame = pd.DataFrame(rows)
                frame.insert(0, "factor", factor)
                frame.insert(0, "level", level)
                frame["group"] = frame["group"].astype(str)
                frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def jsonable(obj: Any) -> Any:
    """A copy that json.dumps writes as strict JSON: NaN -> None, +-inf -> "inf"/"-inf",
    numpy scalars and arrays -> Python numbers and lists."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj
