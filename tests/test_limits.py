"""Detection limits: recall per width and SNR, false alarms, and the smallest width
from which every wider fault is found."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from diagnostics.evaluation.limits import detection_limits, limit_width, limits_table

NORMAL, INNER = 0, 1


def _windows(rows):
    """rows: (snr_db, width_mm, true, predicted, count) -> y_true, y_pred, meta."""
    y_true, y_pred, meta = [], [], []
    for snr, width, true, pred, count in rows:
        y_true += [true] * count
        y_pred += [pred] * count
        meta += [{"snr_db": snr, "fault_width_mm": width, "fault_depth_mm": 0.5 * (width > 0)}] * count
    return np.array(y_true), np.array(y_pred), pd.DataFrame(meta)


def test_the_limit_is_the_smallest_width_from_which_every_wider_one_is_recalled():
    widths = [{"width_mm": 0.1, "recall": 0.95}, {"width_mm": 0.2, "recall": 0.5},
              {"width_mm": 0.5, "recall": 0.92}, {"width_mm": 1.0, "recall": 1.0}]
    assert limit_width(widths, 0.0) == 0.5        # 0.1 is recalled, but 0.2 is not
    assert limit_width(widths, 0.06) is None      # too many false alarms
    assert limit_width(widths, None) is None      # no normal window to count them on
    assert limit_width([{"width_mm": 1.0, "recall": 0.89}], 0.0) is None


def test_limits_per_snr_count_false_alarms_and_recall_of_each_width():
    y_true, y_pred, meta = _windows([
        (0.0, 0.0, NORMAL, NORMAL, 99), (0.0, 0.0, NORMAL, INNER, 1),
        (0.0, 0.2, INNER, INNER, 9), (0.0, 0.2, INNER, NORMAL, 1),
        (0.0, 1.0, INNER, INNER, 10),
        (-6.0, 0.0, NORMAL, INNER, 10), (-6.0, 0.0, NORMAL, NORMAL, 90),
        (-6.0, 0.2, INNER, INNER, 10), (-6.0, 1.0, INNER, INNER, 10),
        (math.inf, 0.2, INNER, NORMAL, 5), (math.inf, 1.0, INNER, INNER, 5),
        (math.inf, 0.0, NORMAL, NORMAL, 5)])
    levels = {level["snr_db"]: level for level in detection_limits(y_true, y_pred, meta)["by_snr"]}
    assert list(levels) == [-6.0, 0.0, "inf"]
    assert levels[0.0]["false_alarm_rate"] == 0.01
    assert [w["recall"] for w in levels[0.0]["widths"]] == [0.9, 1.0]
    assert levels[0.0]["limit_width_mm"] == 0.2
    assert levels[-6.0]["false_alarm_rate"] == 0.1 and levels[-6.0]["limit_width_mm"] is None
    assert levels["inf"]["limit_width_mm"] == 1.0
    assert levels[0.0]["depths"] == [{"depth_mm": 0.5, "n": 20, "recall": 0.95}]
    table = limits_table(detection_limits(y_true, y_pred, meta))
    assert table["limit_width_mm"].isna().tolist() == [True, False, False]
    assert table["limit_width_mm"].tolist()[1:] == [0.2, 1.0]
