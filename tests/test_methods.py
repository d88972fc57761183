"""The envelope method's pieces, the estimator parameters and the channel mapping
that lets methods carry across machines."""
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from datagen import simulate
from datagen.dataset import CLASSES
from diagnostics.errors import ArgumentError, WindowError
from diagnostics.representations.window_features import EnvelopeOrderFeatures, window_frame
from diagnostics.methods import make_method
from diagnostics.methods.base import balanced_weights, shortest_record
from diagnostics.evaluation.findings import bpfi_found
from diagnostics.methods.envelope import (channel_scores,
                                          classify_lines, fit_thresholds, macro_f1,
                                          window_scores)
from diagnostics.representations.windows import WindowSpec
from tinydata import machine_with_lines


def bearing_row(shaft_hz, bpfi_hz, bpfo_hz, bsf_hz, ftf_hz=10.0):
    """Record metadata of a machine with one bearing of these lines (Hz: orders of a
    reference shaft at 1 Hz)."""
    return {"machine_bearings": machine_with_lines(shaft_hz, bpfi_hz, bpfo_hz, bsf_hz, ftf_hz),
            "hp_speed_hz": 1.0}


def envelope_scores(x, fs, row, tolerance_bins=None, band_hz=None):
    """channel_scores of one window x (n,) at one tolerance."""
    return channel_scores(x, fs, row, (tolerance_bins,), band_hz)[0]


def window_row(metadata: dict) -> dict:
    """A simulation's metadata as a window's meta row (its rate as window_fs)."""
    return {**metadata, "window_fs": metadata["fs"]}


def test_a_left_bearing_defect_is_heard_best_on_the_left_seat():
    result = simulate(overrides={"fault.location": "support_left", "fault.width_mm": 0.2,
                                 "fault.depth_mm": 0.01})
    meta = result.metadata
    row = window_row(meta)
    n = 16384
    left = result.channels["acc_bL1_y"][:n]
    right = result.channels["acc_bR1_y"][:n]
    alone = {name: envelope_scores(x, meta["fs"], row) for name, x in
             (("left", left), ("right", right))}
    assert alone["left"]["line_db_inner"] > alone["right"]["line_db_inner"]
    both, narrow = window_scores(np.stack([right, left]), row, (None, 1.0))
    assert narrow["line_db_inner"] == max(envelope_scores(x, meta["fs"], row, 1.0)["line_db_inner"]
                                          for x in (left, right))
    assert both["line_db_inner"] == alone["left"]["line_db_inner"]
    assert both["estimated_fault_hz"] == alone["left"]["estimated_fault_hz"]
    assert abs(both["estimated_fault_hz"] - meta["bpfi_hz"]) <= both["bin_hz"]
    for name in ("outer", "rolling_element"):
        assert both[f"line_db_{name}"] == max(s[f"line_db_{name}"] for s in alone.values())


@pytest.fixture(scope="module")
def healthy_and_intermediate():
    """A healthy record (reporting support_right's lines, as a sweep's do) and an
    inner-race fault on an intermediate bearing (speed
    ratio 1.3, BPFI 37.46 Hz), 16384 samples of both support seats each."""
    out = []
    for fault, location in (("normal", "support_right"), ("inner", "intermediate_right")):
        result = simulate(overrides={"fault.type": fault, "fault.location": location,
                                     "operating.speed_ratio": 1.3, "fault.width_mm": 0.4,
                                     "simulation.duration_s": 0.7})
        window = np.stack([result.channels[c][:16384] for c in ("acc_bR1_y", "acc_bL1_y")])
        out.append((window, window_row(result.metadata)))
    return out


def test_methods_read_the_machine_not_the_fault_columns(healthy_and_intermediate):
    """The fault columns (bpfi_hz, *_order, bearing_model, ...)
    describe the faulted bearing, so they give the fault away: swapping a healthy and a
    faulty record's leaves every envelope score and feature as it was."""
    (healthy, healthy_meta), (faulty, faulty_meta) = healthy_and_intermediate
    assert healthy_meta["machine_bearings"] == faulty_meta["machine_bearings"]
    assert healthy_meta["bpfi_hz"] != faulty_meta["bpfi_hz"]
    for window, own, other in ((healthy, healthy_meta, faulty_meta),
                               (faulty, faulty_meta, healthy_meta)):
        assert window_scores(window, own) == window_scores(window, other)
        frames = [window_frame(window[None], pd.DataFrame([meta])) for meta in (own, other)]
        features = [EnvelopeOrderFeatures().fit_transform(frame) for frame in frames]
        np.testing.assert_array_equal(*features)


def test_an_intermediate_bearing_fault_is_located_on_it_untold(healthy_and_intermediate):
    (_, _), (faulty, meta) = healthy_and_intermediate
    scores = window_scores(faulty, meta)[0]
    assert scores["located_at"] == "intermediate_right|intermediate_left"
    assert abs(scores["estimated_fault_hz"] - meta["bpfi_hz"]) <= scores["bin_hz"]


def test_a_bearing_whose_bpfi_is_below_its_shaft_speed_is_passed_over():
    """At a speed ratio of 1.1 the inter-shaft bearing's BPFI (14.8 Hz) is below its
    shaft's 27.3 Hz: the envelope looks at the support bearings alone."""
    result = simulate(overrides={"operating.speed_ratio": 1.1, "simulation.duration_s": 0.7})
    window = result.channels["acc_bR1_y"][None, :16384]
    scores = window_scores(window, window_row(result.metadata))[0]
    assert scores["located_at"] == "support_right|support_left"
    assert abs(scores["estimated_fault_hz"] - result.metadata["bpfi_hz"]) <= scores["bin_hz"]


def test_the_line_standing_highest_above_its_threshold_decides():
    scores = pd.DataFrame({"line_db_inner": [20.0, 5.0, 5.0, 5.0, 16.0],
                           "line_db_outer": [5.0, 20.0, 5.0, 5.0, 19.0],
                           "line_db_rolling_element": [5.0, 5.0, 20.0, 5.0, -np.inf]})
    thresholds = {"inner": 10.0, "outer": 15.0, "rolling_element": 10.0}
    pred, class_scores = classify_lines(scores, thresholds)
    assert [CLASSES[p] for p in pred] == ["inner", "outer", "rolling_element", "normal", "inner"]
    assert class_scores.shape == (5, len(CLASSES)) and np.isfinite(class_scores).all()


def _am_line(f_line_hz: float, fs: float = 25600.0, n: int = 16384) -> np.ndarray:
    """A 6 kHz carrier amplitude-modulated at f_line_hz, plus a little noise."""
    t = np.arange(n) / fs
    noise = 0.01 * np.random.default_rng(1).standard_normal(n)
    return (1 + 0.5 * np.cos(2 * np.pi * f_line_hz * t)) * np.sin(2 * np.pi * 6000 * t) + noise


def test_a_narrow_tolerance_passes_over_a_line_a_few_bins_off_bpfi():
    row = bearing_row(40.0, 250.0, 160.0, 60.0)
    fs, n = 25600.0, 16384
    bin_hz = fs / n
    band = (5000.0, 7000.0)
    off = _am_line(250.0 + 3 * bin_hz)            # inside the default 2 % (5 Hz), not 1 bin
    wide = envelope_scores(off, fs, row, None, band)["line_db_inner"]
    narrow = envelope_scores(off, fs, row, 1.0, band)["line_db_inner"]
    assert wide > 15.0 and narrow < 3.0
    on = _am_line(250.0)
    assert envelope_scores(on, fs, row, 1.0, band)["line_db_inner"] > 15.0


def test_the_fault_frequency_is_located_beyond_the_narrow_search_window():
    """The estimate of where the line near BPFI lies has room for slip whatever the
    decision's window, so its error is measured, not bounded by that window."""
    row = bearing_row(40.0, 250.0, 160.0, 60.0)
    fs, n = 25600.0, 16384
    bin_hz = fs / n
    scores = envelope_scores(_am_line(250.0 + 3 * bin_hz), fs, row, 1.0, (5000.0, 7000.0))
    assert (scores["estimated_fault_hz"] - 250.0) / bin_hz == pytest.approx(3.0, abs=0.2)
    assert scores["line_db_bpfi"] > 15.0
    assert not bpfi_found(pd.DataFrame([scores]), 10.0)[0]      # not at BPFI: not found


def test_bpfi_is_found_only_where_its_own_line_stands_out():
    scores = pd.DataFrame({"line_db_inner": [20.0, 20.0, 5.0],      # sidebands and all
                           "line_db_bpfi": [18.0, -np.inf, 18.0]})  # the line at BPFI
    assert bpfi_found(scores, 10.0).tolist() == [True, False, False]


def test_bpfi_found_on_another_bearing_is_not_found():
    scores = pd.DataFrame({"line_db_inner": [20.0, 20.0], "line_db_bpfi": [18.0, 18.0],
                           "located_at": ["support_right|support_left", "intermediate_right"]})
    truth = pd.Series(["support_left", "support_left"])
    assert bpfi_found(scores, 10.0, truth).tolist() == [True, False]


def test_a_line_narrower_than_half_a_bin_still_has_a_bin_to_look_at():
    """0.6 bins at BPFI scale to 0.24 at BPFO = 0.4 BPFI, which may hold no bin; the
    search keeps at least half a bin on each side, so the bin nearest BPFO is seen."""
    fs, n = 25600.0, 16384
    bin_hz = fs / n
    bpfo = (100 + 0.45) * bin_hz
    row = bearing_row(40.0, bpfo / 0.4, bpfo, 20.0)
    scores = envelope_scores(_am_line(bpfo), fs, row, 0.6, (5000.0, 7000.0))
    assert scores["line_db_outer"] > 15.0


@pytest.mark.parametrize("params, needle", [({"tolerance": 1.0}, "unknown parameter(s) tolerance"),
                                            ({"tolerance_bins": 0}, "tolerance_bins = 0"),
                                            ({"tolerance_bins": "1"}, "tolerance_bins = '1'")])
def test_bad_envelope_parameters_are_one_clear_error(params, needle):
    with pytest.raises(ArgumentError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        make_method("envelope", **params)


def test_macro_f1_counts_as_sklearn_does_with_absent_classes():
    from sklearn.metrics import f1_score

    rng = np.random.default_rng(3)
    for n, labels in ((50, 4), (40, 2), (1, 1)):     # some classes absent from y, or from both
        scores = pd.DataFrame({f"line_db_{name}": rng.normal(10, 8, n)
                               for name in ("inner", "outer", "rolling_element")})
        y = rng.integers(0, labels, n)
        thresholds = {"inner": 12.0, "outer": 9.0, "rolling_element": 15.0}
        pred, _ = classify_lines(scores, thresholds)
        expected = f1_score(y, pred, labels=list(range(len(CLASSES))), average="macro",
                            zero_division=0)
        assert macro_f1(scores, y, thresholds) == pytest.approx(expected, abs=1e-12)


def test_thresholds_are_fitted_to_the_data_given():
    rng = np.random.default_rng(0)
    n = 200
    y = rng.integers(0, 2, n)          # normal or inner
    scores = pd.DataFrame({"line_db_inner": np.where(y == 1, 25.0, 8.0) + rng.normal(0, 1, n),
                           "line_db_outer": rng.normal(5, 1, n),
                           "line_db_rolling_element": rng.normal(5, 1, n)})
    thresholds = fit_thresholds(scores, y)
    assert 10.0 <= thresholds["inner"] <= 23.0
    pred, _ = classify_lines(scores, thresholds)
    assert np.mean(pred == y) == 1.0


def test_channels_map_to_what_a_dataset_has():
    cwru = SimpleNamespace(channels=["acc_DE", "acc_FE"], root="cwru")
    one = WindowSpec(channels=["acc_bR1_y"])
    assert one.for_dataset(cwru).channels == ("acc_DE",)
    two = WindowSpec(channels=["acc_bR1_y", "acc_bL1_y"])
    assert two.for_dataset(cwru, partial=True).channels == ("acc_DE",)
    with pytest.raises(WindowError, match="no channel 'acc_bR1_y'"):
        two.for_dataset(cwru)
    kept = WindowSpec(channels=["acc_FE", "acc_bL1_y"])
    assert kept.for_dataset(cwru, partial=True).channels == ("acc_FE",)
    assert WindowSpec().for_dataset(cwru).channels == ("acc_DE",)


def test_the_envelope_window_fits_the_train_and_val_records_as_resampled():
    records = pd.DataFrame({"split": ["train", "val", "test"], "n_samples": [25600, 30000, 5000],
                            "fs": [25600.0] * 3, "hp_speed_hz": [20.0, 20.0, 20.0]})
    dataset = SimpleNamespace(read=lambda columns, split: records[records["split"].isin(split)]
                              [columns])

    def length(**options) -> int:
        return shortest_record(dataset, WindowSpec(length=None, **options))

    assert length() == 25600                         # the short test record is not looked at
    assert length(target_fs=12800.0) == 12800
    assert length(samples_per_rev=64) == 1280        # 64 x 20 Hz for 1 s


def test_balanced_weights_are_inverse_to_the_class_counts():
    counts = {"normal": 10, "inner": 70, "outer": 10, "rolling_element": 10}
    labels = [CLASSES.index(c) for c, n in counts.items() for _ in range(n)]
    y = np.repeat(labels, 3)                          # three windows a record
    meta = pd.DataFrame({"record_index": np.repeat(np.arange(100), 3)})
    weights = dict(zip(CLASSES, balanced_weights(y, meta)))
    assert weights["normal"] == pytest.approx(100 / (4 * 10))
    assert weights["inner"] == pytest.approx(100 / (4 * 70))
    assert sum(weights[c] * n for c, n in counts.items()) == pytest.approx(100)


def test_class_weights_are_checked():
    from diagnostics.models.wdcnn import TrainConfig
    assert TrainConfig(class_weights=[1, 2, 3, 4]).class_weights == (1.0, 2.0, 3.0, 4.0)
    with pytest.raises(ValueError, match="class_weights"):
        TrainConfig(class_weights=[1.0, -1.0, 1.0, 1.0])


@pytest.mark.parametrize("name, method", [("cnn.toml", "cnn"), ("ratios.toml", "features-rf"),
                                          ("ratios.toml", "features-linear"),
                                          *(("linemap.toml", m) for m in
                                            ("features-rf", "features-linear"))])
def test_the_bench_parameter_files_are_valid_method_parameters(name, method):
    import tomllib
    from pathlib import Path
    path = Path(__file__).resolve().parents[1] / "configs" / "bench" / name
    params = tomllib.loads(path.read_text())
    built = make_method(method, **params).params
    assert {key: built[key] for key in params} == params
