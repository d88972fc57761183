"""Detection limits: how narrow a fault a method still finds, at each noise level.

Per SNR (a window's record's snr_db; ``inf`` for clean records): the false-alarm rate
(the share of normal windows called faulty), the recall of every fault width and of
every fault depth (the share of a fault's windows given their own class), and the
detection limit, the smallest width from which every wider fault is recalled at
RECALL_GOAL or more while the false alarms stay at FALSE_ALARM_LIMIT or less (None
when no width qualifies, or the SNR has no normal window to count false alarms on).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from datagen.dataset import CLASSES

RECALL_GOAL = 0.90
FALSE_ALARM_LIMIT = 0.05
NORMAL = CLASSES.index("normal")


def _recalls(hit: np.ndarray, values: np.ndarray, name: str) -> list[dict[str, Any]]:
    """Recall (share of hits) and window count for each distinct value, ascending (an
    unknown value, NaN, is left out)."""
    rows = []
    for value in np.unique(values[~np.isnan(values)]):
        chosen = values == value
        rows.append({name: float(value), "n": int(chosen.sum()),
                     "recall": float(hit[chosen].mean())})
    return rows


def limit_width(widths: list[dict[str, Any]], false_alarm_rate: float | None) -> float | None:
    """The smallest width_mm from which every wider row's recall is >= RECALL_GOAL, if
    the false-alarm rate is known and <= FALSE_ALARM_LIMIT; None otherwise."""
    if false_alarm_rate is None or false_alarm_rate > FALSE_ALARM_LIMIT:
        return None
    limit = None
    for row in sorted(widths, key=lambda r: -r["width_mm"]):
        if row["recall"] < RECALL_GOAL:
            break
        limit = row["width_mm"]
    return limit


COLUMNS = ("snr_db", "fault_width_mm", "fault_depth_mm")


def detection_limits(y_true, y_pred, meta: pd.DataFrame) -> dict[str, Any]:
    """The criterion and, for every SNR in ascending order: snr_db, n_normal,
    false_alarm_rate, widths (width_mm, n, recall), depths (depth_mm, n, recall) and
    limit_width_mm. y_true, y_pred (n,) class indices; meta one row per window with
    snr_db, fault_width_mm and fault_depth_mm."""
    y_true, y_pred = np.asarray(y_true), np.asarray(y_pred)
    snr = meta["snr_db"].to_numpy(dtype=float)
    snr = np.where(np.isnan(snr), np.inf, snr)         # a measured record: as recorded
    width = meta["fault_width_mm"].to_numpy(dtype=float)
    depth = meta["fault_depth_mm"].to_numpy(dtype=float)
    levels = []
    for level in np.unique(snr):
        at = snr == level
        normal, faulty = at & (y_true == NORMAL), at & (y_true != NORMAL)
        false_alarms = float(np.mean(y_pred[normal] != NORMAL)) if normal.any() else None
        hit = (y_pred == y_true)[faulty]
        widths = _recalls(hit, width[faulty], "width_mm")
        levels.append({"snr_db": float(level) if math.isfinite(level) else "inf",
                       "n_normal": int(normal.sum()), "false_alarm_rate": false_alarms,
                       "widths": widths,
                       "depths": _recalls(hit, depth[faulty], "depth_mm"),
                       "limit_width_mm": limit_width(widths, false_alarms)})
    return {"criterion": {"recall_at_least": RECALL_GOAL,
                          "false_alarms_at_most": FALSE_ALARM_LIMIT,
                          "recall": "a fault window given its own class",
                          "false_alarm": "a normal window given any fault class"},
            "by_snr": levels}


def limits_table(limits: dict[str, Any]) -> pd.DataFrame:
    """One row per SNR: snr_db, false_alarm_rate, limit_width_mm and the recall of
    each width (columns ``recall_<w>mm``)."""
    rows = []
    for level in limits["by_snr"]:
        row = {"snr_db": level["snr_db"], "false_alarm_rate": level["false_alarm_rate"],
               "limit_width_mm": level["limit_width_mm"]}
        row.update({f"recall_{w['width_mm']:g}mm": w["recall"] for w in level["widths"]})
        rows.append(row)
    return pd.DataFrame(rows)
