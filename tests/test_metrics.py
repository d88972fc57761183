"""Metrics on small hand-made arrays whose values are worked out by hand in the comments."""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from diagnostics.evaluation.metrics import (aggregate_records, breakdown, evaluate, evaluation_table,
                                 inner_vs_rest_auc, jsonable, speed_bins, speed_group_hz,
                                 summary)

Y_TRUE = np.array([0, 0, 1, 1, 1, 2, 3, 3])
Y_PRED = np.array([0, 1, 1, 1, 0, 2, 3, 2])
SCORES = np.array([[0.6, 0.1, 0.2, 0.1],
                   [0.2, 0.6, 0.1, 0.1],
                   [0.1, 0.8, 0.05, 0.05],
                   [0.1, 0.7, 0.1, 0.1],
                   [0.5, 0.3, 0.1, 0.1],
                   [0.1, 0.2, 0.6, 0.1],
                   [0.0, 0.1, 0.1, 0.8],
                   [0.1, 0.4, 0.45, 0.05]])
META = pd.DataFrame({
    "record_id": ["a", "a", "b", "b", "b", "c", "d", "d"],
    "snr_db": [math.inf, math.inf, 0.0, 0.0, math.inf, math.inf, 0.0, 0.0],
    "hp_speed_hz": [20.0, 20.0, 25.0, 25.0, 25.0, 30.0, 40.0, 40.0],
    "fault_width_mm": [0.0, 0.0, 0.3, 0.3, 0.3, 0.3, 0.5, 0.5],
    "fault_location": ["support_right"] * 2 + ["support_left"] * 3 + ["support_right"] * 3,
})


def test_summary_matches_hand_computed_values():
    stats = summary(Y_TRUE, Y_PRED, SCORES)
    assert stats["n"] == 8
    assert stats["accuracy"] == pytest.approx(5 / 8)
    # F1 per class: 1/2, 2/3, 2/3, 2/3
    assert stats["macro_f1"] == pytest.approx((0.5 + 3 * 2 / 3) / 4)
    assert stats["recall"] == pytest.approx({"normal": 1 / 2, "inner": 2 / 3, "outer": 1.0,
                                             "rolling_element": 1 / 2})
    assert stats["confusion_matrix"] == [[1, 1, 0, 0], [1, 2, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]
    # inner scores of the positives 0.8, 0.7, 0.3 against 0.1, 0.6, 0.2, 0.1, 0.4: 13 of 15 pairs
    assert stats["auc_inner_vs_rest"] == pytest.approx(13 / 15)
    json.dumps(stats)


def test_one_class_cases_give_nan():
    assert math.isnan(inner_vs_rest_auc([1, 1], SCORES[:2]))
    assert math.isnan(inner_vs_rest_auc([0, 2], SCORES[:2]))
    stats = summary([1, 1], [1, 0])
    assert math.isnan(stats["auc_inner_vs_rest"]) and math.isnan(stats["recall"]["normal"])
    assert stats["recall"]["inner"] == 0.5


def test_breakdown_by_snr_and_location():
    table = breakdown(Y_TRUE, Y_PRED, SCORES, META, "snr")
    assert table["group"].tolist() == [0.0, math.inf]
    # 0 dB: true 1 1 3 3, predicted 1 1 3 2; inner 0.8, 0.7 against 0.1, 0.4
    assert table["accuracy"].tolist() == [0.75, 0.5]
    assert table["auc_inner_vs_rest"].tolist() == pytest.approx([1.0, 2 / 3])
    assert table["n"].tolist() == [4, 4]
    by_location = breakdown(Y_TRUE, Y_PRED, SCORES, META, "location")
    left = by_location.set_index("group").loc["support_left"]
    assert left["accuracy"] == pytest.approx(2 / 3) and math.isnan(left["auc_inner_vs_rest"])
    severity = breakdown(Y_TRUE, Y_PRED, SCORES, META, "severity").set_index("group")
    assert severity.loc[0.3, "recall_outer"] == 1.0 and severity.loc[0.5, "n"] == 2
    with pytest.raises(ValueError, match="no column 'load_hp'"):
        breakdown(Y_TRUE, Y_PRED, SCORES, META, "load_hp")


def test_healthy_records_are_no_location_and_a_missing_factor_is_its_own_group():
    meta = META.assign(fault_type=[["normal", "inner", "outer", "rolling_element"][k]
                                   for k in Y_TRUE],
                       fault_depth_mm=[0.0, 0.0, 1.0, 1.0, 1.0, np.nan, np.nan, np.nan])
    by_location = breakdown(Y_TRUE, Y_PRED, SCORES, meta, "location").set_index("group")
    # the two normal windows (0 right of 2) leave support_right: outer 1/1, rolling 1/2
    assert by_location["n"].to_dict() == {"healthy": 2, "support_left": 3, "support_right": 3}
    assert by_location.loc["support_right", "accuracy"] == pytest.approx(2 / 3)
    assert by_location.loc["healthy", "accuracy"] == pytest.approx(1 / 2)
    by_depth = breakdown(Y_TRUE, Y_PRED, SCORES, meta, "fault_depth_mm").set_index("group")
    assert by_depth["n"].to_dict() == {0.0: 2, 1.0: 3, "n/a": 3}


def test_speed_bins():
    speeds = np.array([20.0, 25.0, 30.0, 40.0])
    assert speed_bins(speeds, 2).tolist() == ["[20, 30) Hz"] * 2 + ["[30, 40] Hz"] * 2
    # A few distinct speeds, the default: each its own group (50 Hz is not pooled with 60 Hz).
    assert speed_bins(np.array([60.0, 50.0, 50.0])).tolist() == ["60 Hz", "50 Hz", "50 Hz"]
    assert speed_bins(np.linspace(20, 60, 41)).nunique() == 4
    assert [speed_group_hz(g) for g in ("60 Hz", "[20, 30) Hz", "[30, 40] Hz", "outside")] \
        == [(60.0, 60.0), (20.0, 30.0), (30.0, 40.0), (math.inf, math.inf)]
    assert speed_bins(speeds, [0, 25, 50]).tolist() == ["[0, 25) Hz"] + ["[25, 50] Hz"] * 3
    assert speed_bins(np.array([60.0, 10.0]), [0, 50]).tolist() == ["outside", "[0, 50] Hz"]
    assert speed_bins(np.array([30.0, 30.0]), 3).nunique() == 1
    table = breakdown(Y_TRUE, Y_PRED, SCORES, META, "speed", bins=[0, 5, 25, 50])
    assert table["group"].tolist() == ["[5, 25) Hz", "[25, 50] Hz"]  # in edge order
    assert table["n"].tolist() == [2, 6]
    with pytest.raises(ValueError, match="ascending"):
        speed_bins(speeds, [10, 5])


def test_record_aggregation():
    y, pred, scores, meta = aggregate_records(Y_TRUE, Y_PRED, SCORES, META, "vote")
    # a: votes 0, 1 tie -> mean scores 0.40 vs 0.35 pick 0; b: 1 1 0 -> 1; c: 2;
    # d: votes 3, 2 tie -> mean 0.425 vs 0.275 pick 3
    assert y.tolist() == [0, 1, 2, 3] and pred.tolist() == [0, 1, 2, 3]
    np.testing.assert_allclose(scores[0], [0.4, 0.35, 0.15, 0.1])
    assert meta["record_id"].tolist() == ["a", "b", "c", "d"]
    assert meta["n_windows"].tolist() == [2, 3, 1, 2]
    flipped = SCORES.copy()
    flipped[4] = [0.97, 0.01, 0.01, 0.01]
    _, mean_pred, _, _ = aggregate_records(Y_TRUE, Y_PRED, flipped, META, "mean")
    # b: mean normal (0.1 + 0.1 + 0.97) / 3 = 0.39, inner (0.8 + 0.7 + 0.01) / 3 = 0.503
    assert mean_pred.tolist() == [0, 1, 2, 3]
    flipped[2:4] = [[0.5, 0.4, 0.05, 0.05]] * 2
    _, mean_pred, _, _ = aggregate_records(Y_TRUE, Y_PRED, flipped, META, "mean")
    assert mean_pred[1] == 0  # normal 0.657 over inner 0.27; the vote still says inner
    with pytest.raises(ValueError, match="different labels"):
        aggregate_records(Y_TRUE[::-1], Y_PRED, SCORES, META)
    with pytest.raises(ValueError, match="needs scores"):
        aggregate_records(Y_TRUE, Y_PRED, None, META, "mean")


def test_evaluate_report_and_table():
    report = evaluate(Y_TRUE, Y_PRED, SCORES, META, bins=2)
    assert report["windows"]["overall"]["accuracy"] == pytest.approx(5 / 8)
    assert report["records"]["overall"]["accuracy"] == 1.0
    assert [row["group"] for row in report["windows"]["by_speed"]] == ["[20, 30) Hz",
                                                                       "[30, 40] Hz"]
    assert {"by_snr", "by_speed", "by_severity", "by_location"} <= set(report["records"])
    text = json.dumps(jsonable(report), allow_nan=False)
    assert '"group": "inf"' in text and "null" in text
    table = evaluation_table(report)
    assert table.iloc[0][["level", "factor", "group"]].tolist() == ["windows", "all", "all"]
    assert set(table["level"]) == {"windows", "records"}
    assert len(table) == 2 * (1 + 2 + 2 + 3 + 2)  # per level: all, snr, speed, severity, location
    assert "recall_rolling_element" in table


def test_bad_inputs():
    with pytest.raises(ValueError, match="expected two"):
        summary([0, 1], [0])
    with pytest.raises(ValueError, match=r"indices in \[0, 3\]"):
        summary([0, 4], [0, 1])
    with pytest.raises(ValueError, match="scores"):
        summary([0, 1], [0, 1], np.ones((2, 3)))
    with pytest.raises(ValueError, match="meta has 2 rows"):
        breakdown(Y_TRUE, Y_PRED, SCORES, META.iloc[:2], "snr")


def test_a_measured_recording_cut_into_records_gets_one_vote():
    """The records cut from one recording share its run_id: the recording is voted
    once by all its windows (two records of "a": 3 windows inner, 1 normal), not once
    per record; a recording of one record stays one."""
    import pandas as pd
    from diagnostics.evaluation.split_report import Predictions, recording_votes
    from diagnostics.representations.windows import CLASSES
    inner, normal = CLASSES.index("inner"), CLASSES.index("normal")
    meta = pd.DataFrame({"record_id": ["a-000", "a-000", "a-001", "a-001", "b-000"],
                         "run_id": ["a", "a", "a", "a", "b"]})
    y_true = np.array([inner] * 4 + [normal])
    y_pred = np.array([inner, inner, inner, normal, normal])
    scores = np.eye(len(CLASSES))[y_pred]
    votes = recording_votes(Predictions(y_true, y_pred, scores, meta, ["acc"]))
    assert votes == [
        {"recording": "a", "true": "inner", "vote": "inner", "n_windows": 4,
         "inner_share": 0.75, "faulty_share": 0.75},
        {"recording": "b", "true": "normal", "vote": "normal", "n_windows": 1,
         "inner_share": 0.0, "faulty_share": 0.0}]
