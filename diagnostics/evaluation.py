"""Evaluate a trained method on a dataset split: metrics, breakdowns, predictions,
and for the envelope method how well it finds BPFI and where it puts it."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from datagen.dataset import open_dataset, read_records

from .methods import Method, Predictions
from .metrics import aggregate_records, evaluate, evaluation_table, jsonable
from .windows import CLASSES

EVALUATION_FILE = "metrics.json"


def bpfi_found(scores: pd.DataFrame, threshold_db: float,
               fault_locations: pd.Series | None = None) -> np.ndarray:
    """Windows (n,) in which the envelope method finds BPFI: its inner-race score
    reaches ``threshold_db``, the line it locates near BPFI is itself a spectral peak
    standing that far above its background (sidebands alone do not count) and, given
    the true ``fault_locations`` (n,), it puts the fault on that bearing (one of the
    positions in ``located_at``)."""
    found = ((scores["line_db_inner"] >= threshold_db)
             & (scores["line_db_bpfi"] >= threshold_db)).to_numpy()
    if fault_locations is not None:
        found = found & np.array([isinstance(true, str) and isinstance(located, str)
                                  and true in located.split("|")
                                  for true, located in zip(fault_locations, scores["located_at"])],
                                 dtype=bool)
    return found


def bpfi_findings(pred: Predictions, threshold_db: float) -> dict:
    """For the inner-race windows: the share in which BPFI was found on the faulted
    bearing (:func:`bpfi_found`), overall and by severity, and the error of the estimated
    fault frequency against the record's BPFI (Hz and bins) where it was found."""
    inner = pred.y_true == CLASSES.index("inner")
    if not inner.any():
        return {"n_inner_windows": 0}
    scores, meta = pred.extra[inner], pred.meta[inner]
    error_hz = np.abs(scores["estimated_fault_hz"].to_numpy() - meta["bpfi_hz"].to_numpy())
    found = bpfi_found(scores, threshold_db, meta["fault_location"])
    error_bins = (error_hz / scores["bin_hz"].to_numpy())[found]
    by_width = (pd.DataFrame({"width": meta["fault_width_mm"].to_numpy(), "found": found})
                .groupby("width")["found"].agg(["mean", "size"]).reset_index())
    return {
        "n_inner_windows": int(inner.sum()),
        "found_rate": float(found.mean()),
        "median_error_hz": float(np.median(error_hz[found])) if found.any() else None,
        "median_error_bins": float(np.median(error_bins)) if found.any() else None,
        "within_one_bin_rate": float(np.mean(error_bins <= 1.0)) if found.any() else None,
        "by_severity": [{"fault_width_mm": float(r.width), "found_rate": float(r["mean"]),
                         "n": int(r["size"])} for _, r in by_width.iterrows()],
    }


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


def records_without_window(pred: Predictions, dataset: Path, split: str) -> int:
    """How many records of the split are too short (at the windows' rate) to hold one
    of the method's windows, and so are in none of its figures."""
    records = read_records(dataset, split=split, columns=["record_id"])
    return int(len(records) - pred.meta["record_id"].nunique())


def run_evaluation(method: Method, rundir: Path, dataset: Path, split: str, out: Path) -> dict:
    """Predict ``split`` of ``dataset`` with ``method`` and write into ``out``:
    metrics.json (every figure, with the method, dataset and split that produced it),
    metrics.csv (the breakdown table) and predictions.csv (per window)."""
    pred = method.predict(dataset, split)
    report = evaluate(pred.y_true, pred.y_pred, pred.scores, pred.meta)
    manifest = open_dataset(dataset).manifest
    report.update({"method": method.name, "rundir": str(Path(rundir).resolve()),
                   "dataset": str(Path(dataset).resolve()),
                   "dataset_name": manifest.get("config", {}).get("name", Path(dataset).name),
                   "split": split, "options": method.options.__dict__,
                   "channels": pred.channels,
                   "records_without_window": records_without_window(pred, dataset, split)})
    records = aggregate_records(pred.y_true, pred.y_pred, pred.scores, pred.meta)
    report["alarms"] = {"windows": alarm_rates(pred.y_true, pred.y_pred),
                        "records": alarm_rates(records[0], records[1])}
    if method.name == "envelope":
        report["bpfi"] = bpfi_findings(pred, method.params["thresholds_db"]["inner"])
    out.mkdir(parents=True, exist_ok=True)
    (out / EVALUATION_FILE).write_text(json.dumps(jsonable(report), indent=2) + "\n")
    evaluation_table(report).to_csv(out / "metrics.csv", index=False)
    predictions_frame(pred).to_csv(out / "predictions.csv", index=False)
    return report
