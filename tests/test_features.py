"""Time and envelope-order features on signals with known answers, and the baselines."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.special import gamma

from diagnostics.representations.envelope_lines import envelope_order_features
from diagnostics.representations.window_features import (ABSOLUTE_TIME_FEATURES, TIME_FEATURES,
                                                         EnvelopeOrderFeatures, TimeFeatures,
                                                         make_pipeline, time_features,
                                                         window_frame)
from tinydata import one_bearing_machine, simulated_row, windows_of, write_shards

FS = 25600.0
BPFI, BPFO = 4.9154, 3.0846


def feature(X, name):
    return time_features(X)[..., TIME_FEATURES.index(name)]


def test_sine_statistics():
    t = np.arange(25600) / FS
    sine = 2.0 * np.sin(2 * np.pi * 10.0 * t)  # 2560 samples a period
    assert feature(sine[None], "crest_factor")[0, 0] == pytest.approx(math.sqrt(2), rel=1e-4)
    assert feature(sine[None], "kurtosis")[0, 0] == pytest.approx(1.5, rel=1e-4)
    assert feature(sine[None], "skewness")[0, 0] == pytest.approx(0.0, abs=1e-6)
    assert feature(sine[None], "rms")[0, 0] == pytest.approx(math.sqrt(2), rel=1e-6)
    assert feature(sine[None], "std")[0, 0] == pytest.approx(math.sqrt(2), rel=1e-6)
    assert feature(sine[None], "mean_abs")[0, 0] == pytest.approx(4 / math.pi, rel=1e-4)
    assert feature(sine[None], "peak_to_peak")[0, 0] == pytest.approx(4.0, rel=1e-4)
    assert feature(sine[None], "shape_factor")[0, 0] == pytest.approx(math.pi / (2 * math.sqrt(2)),
                                                                      rel=1e-4)
    assert feature(sine[None], "impulse_factor")[0, 0] == pytest.approx(math.pi / 2, rel=1e-4)
    mean_sqrt = gamma(0.75) / (math.sqrt(math.pi) * gamma(1.25))  # mean of sqrt|sin|
    assert feature(sine[None], "clearance_factor")[0, 0] == pytest.approx(
        1 / mean_sqrt ** 2, rel=1e-3)


def test_impulses_raise_kurtosis_and_crest():
    rng = np.random.default_rng(1)
    noise = rng.standard_normal(20000)
    impulsive = noise.copy()
    impulsive[::1000] += 25.0
    k_noise, k_imp = feature(np.stack([noise, impulsive]), "kurtosis")[:, 0]
    assert k_noise == pytest.approx(3.0, abs=0.15)
    assert k_imp > 10.0
    crest = feature(np.stack([noise, impulsive]), "crest_factor")[:, 0]
    assert crest[1] > 2 * crest[0]


def test_time_transformer_layout_and_constant_windows():
    rng = np.random.default_rng(2)
    X = rng.standard_normal((4, 3, 512))
    X[1] = 0.0
    transformer = TimeFeatures().fit(X)
    out = transformer.transform(X)
    assert out.shape == (4, 3 * len(TIME_FEATURES)) and np.all(np.isfinite(out))
    assert np.all(out[1] == 0)
    names = transformer.get_feature_names_out()
    assert names[len(TIME_FEATURES) + TIME_FEATURES.index("kurtosis")] == "ch1_kurtosis"
    np.testing.assert_allclose(out[2, len(TIME_FEATURES):2 * len(TIME_FEATURES)],
                               time_features(X[2:3, 1])[0, 0])
    with pytest.raises(ValueError, match="2 channels: fitted on 3"):
        transformer.transform(X[:, :2])
    frame = window_frame(X, pd.DataFrame({"snr_db": np.arange(4.0)}))
    np.testing.assert_array_equal(TimeFeatures().fit_transform(frame), out)


def test_scale_free_time_features_do_not_change_with_the_signal_level():
    X = np.random.default_rng(3).standard_normal((5, 2, 512))
    ratios = [n for n in TIME_FEATURES if n not in ABSOLUTE_TIME_FEATURES]
    transformer = TimeFeatures(ratios).fit(X)
    out = transformer.transform(X)
    assert out.shape == (5, 2 * len(ratios))
    np.testing.assert_allclose(transformer.transform(40.0 * X), out, rtol=1e-9)
    assert list(transformer.get_feature_names_out()[:2]) == ["ch0_skewness", "ch0_kurtosis"]
    full = TimeFeatures().fit_transform(X).reshape(5, 2, -1)
    np.testing.assert_array_equal(out.reshape(5, 2, -1),
                                  full[:, :, [TIME_FEATURES.index(n) for n in ratios]])
    saved_before_names = TimeFeatures().fit(X)
    del saved_before_names.names              # as a pipeline pickled before the option
    np.testing.assert_array_equal(saved_before_names.transform(X), full.reshape(5, -1))
    with pytest.raises(ValueError, match="'entropy'"):
        TimeFeatures(["rms", "entropy"]).fit(X)
    with pytest.raises(ValueError, match="time_features"):
        make_pipeline("rf", time_features=[])


def fault_window(rate_order, shaft_hz, n, rng, snr_amp=0.3):
    """Impulses at rate_order * shaft_hz, each ringing at 4 kHz, plus white noise."""
    t = np.arange(n) / FS
    x = snr_amp * rng.standard_normal(n)
    if rate_order:
        period = 1 / (rate_order * shaft_hz)
        for t0 in np.arange(rng.uniform(0, period), t[-1], period):
            tail = t >= t0
            x[tail] += np.exp(-(t[tail] - t0) * 2000) * np.sin(2 * np.pi * 4000 * (t[tail] - t0))
    return x


def frame_of(windows, shaft_hz):
    n = len(windows)
    meta = pd.DataFrame({"window_fs": np.full(n, FS), "hp_speed_hz": shaft_hz,
                         "machine_bearings": [one_bearing_machine() for _ in shaft_hz]})
    return window_frame(np.asarray(windows)[:, None, :], meta)


def test_envelope_orders_point_at_the_fault_across_speeds():
    rng = np.random.default_rng(3)
    shafts = np.array([25.0, 40.0])
    windows = [fault_window(BPFI, s, 8192, rng) for s in shafts]
    transformer = EnvelopeOrderFeatures(func=envelope_order_features).fit(frame_of(windows, shafts))
    out = transformer.transform(frame_of(windows, shafts))
    names = list(transformer.get_feature_names_out())
    assert out.shape == (2, len(names)) and len(names) == 5 * 3 + 2
    fault_columns = [names.index(f"ch0_env_{b}_1x") for b in ("bpfo", "bsf", "ftf")]
    for row in out:
        assert row[names.index("ch0_env_bpfi_1x")] > row[fault_columns].max() + 0.3


def test_envelope_orders_beyond_nyquist_read_the_floor():
    rng = np.random.default_rng(4)
    frame = frame_of([fault_window(BPFI, 30.0, 4096, rng)], np.array([30.0]))
    frame["window_fs"] = 600.0  # Nyquist 300 Hz: only orders below about 9.5 are looked up
    out = EnvelopeOrderFeatures(func=envelope_order_features).fit_transform(frame)
    names = list(EnvelopeOrderFeatures().fit(frame).get_feature_names_out())
    assert out[0, names.index("ch0_env_bpfi_2x")] == pytest.approx(-6.0)
    assert out[0, names.index("ch0_env_bpfi_1x")] > -6.0


def test_envelope_rejects_plain_arrays_and_missing_columns():
    with pytest.raises(ValueError, match="expected a DataFrame"):
        EnvelopeOrderFeatures().fit(np.zeros((2, 1, 64)))
    frame = frame_of(np.zeros((2, 64)), np.array([30.0, 30.0])).drop(columns=["machine_bearings"])
    with pytest.raises(ValueError, match="missing column.*machine_bearings"):
        EnvelopeOrderFeatures().fit(frame)


def synthetic_set(n_per_class, seed):
    rng = np.random.default_rng(seed)
    windows, labels, shafts = [], [], []
    for label, order in ((0, 0.0), (1, BPFI), (2, BPFO)):
        for _ in range(n_per_class):
            shaft = rng.uniform(25.0, 40.0)
            windows.append(fault_window(order, shaft, 4096, rng))
            labels.append(label)
            shafts.append(shaft)
    return frame_of(windows, np.array(shafts)), np.array(labels)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["rf", "linear"])
def test_pipelines_fit_and_predict(kind):
    train, y_train = synthetic_set(12, seed=5)
    test, y_test = synthetic_set(6, seed=6)
    model = make_pipeline(kind, envelope_func=envelope_order_features).fit(train, y_train)
    predicted = model.predict(test)
    assert predicted.shape == y_test.shape
    assert np.mean(predicted == y_test) >= 0.9
    assert model.predict_proba(test).shape == (len(test), 3)


def test_pipeline_options():
    X = np.random.default_rng(7).standard_normal((20, 2, 256))
    y = np.arange(20) % 2
    X[y == 1, :, ::32] += 8.0
    model = make_pipeline("rf", features=("time",), seed=1).fit(X, y)
    assert np.mean(model.predict(X) == y) == 1.0
    again = make_pipeline("rf", features=("time",), seed=1).fit(X, y)
    np.testing.assert_array_equal(model.predict_proba(X), again.predict_proba(X))
    with pytest.raises(ValueError, match="pipeline 'svm'"):
        make_pipeline("svm")
    with pytest.raises(ValueError, match="features"):
        make_pipeline("rf", features=("time", "wavelet"))


def test_features_from_simulated_records(tmp_path):
    rows = [simulated_row("a/clean", "train", "inner", duration_s=0.25),
            simulated_row("b/clean", "train", "normal", hp_speed_hz=35.0, duration_s=0.25)]
    X, y, meta = windows_of(write_shards(tmp_path, rows), "train",
                            channels=["acc_bR1_y", "acc_c_y"], length=2048)
    frame = window_frame(X, meta)
    out = EnvelopeOrderFeatures(func=envelope_order_features).fit_transform(frame)
    assert out.shape == (len(X), 2 * 17) and np.all(np.isfinite(out))
    model = make_pipeline("linear", envelope_func=envelope_order_features).fit(frame, y)
    assert set(model.predict(frame)) <= {0, 1}
