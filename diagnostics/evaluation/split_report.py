"""Evaluate a trained method on a dataset split: predictions, metrics, breakdowns, and
whatever figures the method adds of its own (the envelope: where it finds BPFI)."""
from __future__ import annotations

from dataclasses import dataclass, field
import json
from pathlib import Path

import numpy as np
import pandas as pd

from datagen.dataset import CLASSES, DatasetInfo, open_dataset, write_atomic

from .findings import COLUMNS as FINDING_COLUMNS, bpfi_findings
from ..methods import Method
from .limits import COLUMNS as LIMIT_COLUMNS, detection_limits
from .metrics import aggregate_records, evaluate, evaluation_table, jsonable
from ..representations.windows import NOT_DIAGNOSED, inputs_of, load_windows

EVALUATION_FILE = "metrics.json"


@dataclass
class Predictions:
    """Per-window results on one split: labels (n,), predicted labels (n,), scores
    (n, len(CLASSES)) (higher is more of that class), meta (one row per window), the
    channels read, method-specific columns (n rows) such as the envelope's estimated
    fault frequency, and how many records of the split held no window."""

    y_true: np.ndarray
    y_pred: np.ndarray
    scores: np.ndarray
    meta: pd.DataFrame
    channels: list[str]
    extra: pd.DataFrame = field(default_factory=pd.DataFrame)
    records_without_window: int = 0
    records_not_diagnosed: int = 0


def predict_split(method: Method, dataset: str | Path | DatasetInfo, split: str) -> Predictions:
    """Score every window of a split with a trained method, block by block."""
    data = dataset if isinstance(dataset, DatasetInfo) else open_dataset(dataset)
    window = method.window_for(data)
    X, y, meta = load_windows(data, split, window)
    scores, extra = method.decide(X.restricted(), inputs_of(meta))
    undiagnosed = X.records["label"] == NOT_DIAGNOSED
    return Predictions(y, method.labels_of(scores, extra), scores, meta,
                       list(window.channels), extra,
                       int(((X.records["n_windows"] == 0) & ~undiagnosed).sum()),
                       int(undiagnosed.sum()))


ROC_POINTS = 101      # the ROC curve a report keeps, thinned to about this many points


def detection(y_true: np.ndarray, faulty_score: np.ndarray, threshold: float | None,
              meta: pd.DataFrame) -> dict:
    """Healthy against faulty, from the faulty score: the ROC curve (false-alarm rate,
    detection rate, thinned to about ROC_POINTS), its AUC, and at the calibrated
    threshold the operating point, overall and per SNR (None where a side is empty)."""
    from sklearn.metrics import roc_auc_score, roc_curve

    faulty = np.asarray(y_true) != CLASSES.index("normal")
    score = np.asarray(faulty_score, dtype=float)

    def point(mask: np.ndarray) -> dict:
        out = {"n_healthy": int((mask & ~faulty).sum()), "n_faulty": int((mask & faulty).sum()),
               "auc": None, "false_alarm_rate": None, "detection_rate": None}
        if out["n_healthy"] and out["n_faulty"]:
            out["auc"] = float(roc_auc_score(faulty[mask], score[mask]))
        if threshold is not None:
            called = score > threshold
            if out["n_healthy"]:
                out["false_alarm_rate"] = float(called[mask & ~faulty].mean())
            if out["n_faulty"]:
                out["detection_rate"] = float(called[mask & faulty].mean())
        return out

    report = {"threshold": threshold, **point(np.ones(len(score), dtype=bool))}
    if faulty.any() and (~faulty).any():
        far, tpr, _ = roc_curve(faulty, score)
        keep = np.unique(np.linspace(0, len(far) - 1, min(ROC_POINTS, len(far))).astype(int))
        report["roc"] = {"false_alarm_rate": far[keep].tolist(), "detection_rate": tpr[keep].tolist()}
    if "snr_db" in meta:
        snr = meta["snr_db"].to_numpy()
        report["by_snr"] = [{"snr_db": float(s), **point(snr == s)}
                            for s in sorted(set(snr.tolist()), reverse=True)]
    return report


def alarm_rates(y_true: np.ndarray, y_pred: np.ndarray) -> dict:
    """Inner-race recall and the false alarms raised on normal data: the share of
    normal samples predicted faulty (any fault) and predicted inner-race (None where
    there is no such sample)."""
    inner, normal = CLASSES.index("inner"), CLASSES.index("normal")
    is_inner, is_normal = y_true == inner, y_true == normal

    def share(mask, hit):
        return float(np.mean(hit[mask])) if mask.any() else None

    return {"inner_recall": share(is_inner, y_pred == inner),
            "normal_false_alarm_rate": share(is_normal, y_pred != normal),
            "normal_as_inner_rate": share(is_normal, y_pred == inner)}


def alarm_figures(alarm, split: str, y_true: np.ndarray, y_pred: np.ndarray) -> dict | None:
    """The alarm's false-alarm figures per split (metrics.json's ``alarm``): its rule,
    the rate and confidence asked, its thresholds, and on the validation split (where
    it was set) and on this one the healthy windows and the share called faulty; None
    without an alarm."""
    if alarm is None:
        return None
    healthy = np.asarray(y_true) == CLASSES.index("normal")
    return {"rule": alarm.rule, "false_alarm_rate_asked": alarm.false_alarm_rate,
            "delta": alarm.delta, "confidence": 1 - alarm.delta,
            "thresholds": alarm.thresholds, "rank": alarm.rank,
            "windows_needed": alarm.windows_needed, "enough_windows": alarm.enough_windows,
            "splits": {"val": {"n_healthy": alarm.n_healthy,
                               "false_alarm_rate": alarm.val_false_alarm_rate},
                       split: {"n_healthy": int(healthy.sum()),
                               "false_alarm_rate": float(np.mean(
                                   y_pred[healthy] != CLASSES.index("normal")))
                               if healthy.any() else None}}}


SIMULATED_SOURCE = "datagen generate"


def recording_votes(pred: Predictions) -> list[dict]:
    """Per measured recording (the records cut from one recording share its run_id):
    its id, true class, the vote of its windows, their count, and the shares of them
    called inner race and called faulty: the sim-to-real view of a measured dataset."""
    inner, normal = CLASSES.index("inner"), CLASSES.index("normal")
    key = "run_id" if "run_id" in pred.meta else "record_id"
    y_true, y_pred, _, meta = aggregate_records(pred.y_true, pred.y_pred, pred.scores,
                                                pred.meta, key=key)
    codes = pd.factorize(pred.meta[key].reset_index(drop=True))[0]
    members = pd.Series(np.arange(len(codes))).groupby(codes, sort=True).indices
    rows = []
    for code, (true, vote, recording) in enumerate(zip(y_true, y_pred, meta[key])):
        calls = pred.y_pred[members[code]]
        rows.append({"recording": recording, "true": CLASSES[true], "vote": CLASSES[vote],
                     "n_windows": int(len(calls)), "inner_share": float(np.mean(calls == inner)),
                     "faulty_share": float(np.mean(calls != normal))})
    return rows


def predictions_frame(pred: Predictions) -> pd.DataFrame:
    """One row per window: identity, condition, truth, prediction, class scores."""
    keep = [c for c in ("record_id", "run_id", "split", "window_start", "fault_type",
                        "fault_location", "fault_width_mm", "hp_speed_hz", "snr_db",
                        "noise_kind", "bpfi_hz") if c in pred.meta]
    frame = pred.meta[keep].reset_index(drop=True).copy()
    frame["true"] = [CLASSES[i] for i in pred.y_true]
    frame["predicted"] = [CLASSES[i] for i in pred.y_pred]
    for i, name in enumerate(CLASSES):
        frame[f"score_{name}"] = pred.scores[:, i]
    return pd.concat([frame, pred.extra.reset_index(drop=True)], axis=1)


def record_predictions(pred: Predictions) -> pd.DataFrame:
    """One row per record: majority vote of its windows, mean class scores."""
    y_true, y_pred, scores, meta = aggregate_records(pred.y_true, pred.y_pred, pred.scores,
                                                     pred.meta)
    keep = [c for c in ("record_id", "run_id", "split", "fault_type", "fault_location",
                        "fault_width_mm", "hp_speed_hz", "snr_db", "noise_kind", "n_windows")
            if c in meta]
    frame = meta[keep].copy()
    frame["true"] = [CLASSES[i] for i in y_true]
    frame["predicted"] = [CLASSES[i] for i in y_pred]
    for i, name in enumerate(CLASSES):
        frame[f"score_{name}"] = scores[:, i]
    return frame


def evaluation_report(method: Method, pred: Predictions, dataset: DatasetInfo, split: str,
                      rundir: Path | None = None) -> dict:
    """Every figure of an evaluation, with the method, dataset and split that gave it."""
    report = evaluate(pred.y_true, pred.y_pred, pred.scores, pred.meta)
    config = (dataset.manifest or {}).get("config", {})
    report.update({"method": method.name,
                   "rundir": None if rundir is None else str(Path(rundir).resolve()),
                   "dataset": str(dataset.root.resolve()),
                   "dataset_name": config.get("name", dataset.root.name), "split": split,
                   "window": method.window_for(dataset).to_dict(), "channels": pred.channels,
                   "records_without_window": pred.records_without_window,
                   "records_not_diagnosed": pred.records_not_diagnosed,
                   "adapted_on": (getattr(method, "trained_on_", None) or {}).get("adapted_on")})
    records = aggregate_records(pred.y_true, pred.y_pred, pred.scores, pred.meta)
    report["alarms"] = {"windows": alarm_rates(pred.y_true, pred.y_pred),
                        "records": alarm_rates(records[0], records[1])}
    alarm = getattr(method, "alarm_", None)
    report["detection"] = {"false_alarm_rate_asked": getattr(method, "false_alarm_rate", None),
                           **detection(pred.y_true, pred.extra["faulty_score"],
                                       None if alarm is None else 0.0, pred.meta)}
    report["alarm"] = alarm_figures(alarm, split, pred.y_true, pred.y_pred)
    if (dataset.manifest or {}).get("source") != SIMULATED_SOURCE:    # measured recordings
        report["recordings"] = recording_votes(pred)
    if all(column in pred.meta for column in LIMIT_COLUMNS):
        report["detection_limits"] = detection_limits(pred.y_true, pred.y_pred, pred.meta)
    if method.finding_threshold_db is not None and set(FINDING_COLUMNS) <= set(pred.extra):
        report["bpfi"] = bpfi_findings(pred.y_true, pred.meta, pred.extra,
                                       method.finding_threshold_db)
    return report


def write_evaluation(report: dict, pred: Predictions, out: Path) -> None:
    """metrics.json (the report), metrics.csv (its breakdown table) and
    predictions.csv (per window) into ``out``, each written atomically."""
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "metrics.csv", evaluation_table(report).to_csv(index=False).encode())
    write_atomic(out / "predictions.csv", predictions_frame(pred).to_csv(index=False).encode())
    write_atomic(out / EVALUATION_FILE, (json.dumps(jsonable(report), indent=2) + "\n").encode())
