"""Line maps (diagnostics.representations.linemaps): a bearing's lines read in the
squared envelope spectrum over its own background, the same whatever the gain, the resonance or the
speed; and decisions per bearing (diagnostics.representations.bearingwise)."""
import math

import numpy as np
import pytest

from datagen.dataset import CLASSES
from diagnostics.representations.bearingwise import Rows, row_labels, verdicts
from diagnostics.representations.linemaps import HARMONICS, OFFSETS, SERIES, SHAPE, window_maps
from diagnostics.representations.lines import BearingLines

FS = 25600.0
CENTRE = len(OFFSETS) // 2


def impacts(rate_hz: float, ring_hz: float, seconds: float = 1.0, fs: float = FS,
            jitter: float = 0.0, seed: int = 0) -> np.ndarray:
    """Decaying rings at ``rate_hz`` in white noise: a fault's impacts through a
    resonance at ring_hz."""
    rng = np.random.default_rng(seed)
    n = int(seconds * fs)
    x = 0.3 * rng.standard_normal(n)
    t = np.arange(int(0.01 * fs)) / fs
    ring = np.exp(-t / 0.001) * np.sin(2 * math.pi * ring_hz * t)
    for start in np.arange(0, seconds, 1 / rate_hz):
        k = int((start + jitter * rng.standard_normal() / rate_hz) * fs)
        if 0 <= k < n - len(ring):
            x[k:k + len(ring)] += ring
    return x


def bearing(shaft_hz: float, orders=(5.4, 3.6, 2.36, 0.4)) -> BearingLines:
    bpfi, bpfo, bsf, ftf = (o * shaft_hz for o in orders)
    return BearingLines(shaft_hz, bpfi, bpfo, bsf, ftf, ("drive_end",))


def series_row(name: str, harmonic: int = 1) -> int:
    return [s.name for s in SERIES].index(name) * HARMONICS + harmonic - 1


def test_a_fault_stands_out_at_its_own_line_and_nowhere_else():
    b = bearing(30.0)
    maps = window_maps(impacts(b.bpfi_hz, 3000.0)[None, :], FS, (b,))
    assert maps.shape == (1, 1, *SHAPE)
    band = 1                                          # 1.5-3.5 kHz holds the ring
    at = maps[0, 0, band]
    line = at[series_row("bpfi"), CENTRE - 1:CENTRE + 2].max()
    assert line > 10 and at[series_row("bpfi", 2), CENTRE - 1:CENTRE + 2].max() > 6
    for other in ("bpfo", "2bsf", "ftf"):
        assert at[series_row(other), :].max() < line - 4, other


def test_a_gain_and_a_resonance_leave_the_map_as_it_is():
    b = bearing(30.0)
    x = impacts(b.bpfo_hz, 3000.0)
    plain = window_maps(x[None, :], FS, (b,))
    np.testing.assert_allclose(window_maps(1000.0 * x[None, :], FS, (b,)), plain, atol=1e-6)
    row = series_row("bpfo")
    other_ring = window_maps(impacts(b.bpfo_hz, 2200.0)[None, :], FS, (b,))
    assert abs(other_ring[0, 0, 1, row, CENTRE] - plain[0, 0, 1, row, CENTRE]) < 6


def test_the_same_bearing_at_another_speed_draws_the_same_map():
    """Lines are read as orders: a fault at 20 and at 45 Hz peaks in the same cells."""
    maps = []
    for shaft in (20.0, 45.0):
        b = bearing(shaft)
        maps.append(window_maps(impacts(b.bpfi_hz, 3000.0)[None, :], FS, (b,))[0, 0, 1])
    rows = series_row("bpfi"), series_row("bpfi", 2)
    for found in maps:
        assert all(found[r].argmax() in (CENTRE - 1, CENTRE, CENTRE + 1) for r in rows)
        assert found[rows[0]].max() > 10


def test_a_band_above_the_rate_reads_zero():
    b = bearing(30.0)
    maps = window_maps(impacts(b.bpfi_hz, 3000.0, fs=12000.0)[None, :], 12000.0, (b,))
    assert np.all(maps[0, 0, 3] == 0.0)              # 7.5-12.5 kHz does not fit at 12 kHz
    assert maps[0, 0, 1].max() > 10


def test_a_feature_model_reads_a_line_its_neighbours_and_its_background():
    maps = np.zeros((2, *SHAPE), dtype=np.float32)
    centre = len(OFFSETS) // 2
    maps[0, 1, 0, centre + 1] = 12.0           # on the line (within the central offsets)
    maps[1, 1, 0, 0] = 9.0                     # at the edge of the offsets: not on it
    maps[:, 2, 3, :] = 4.0                     # a raised background
    features = Rows(maps, np.arange(2), np.array(["a", "a"], dtype=object)).features
    per_line = features.reshape(2, SHAPE[0], 3, SHAPE[1])   # (rows, bands, summary, lines)
    np.testing.assert_array_equal(per_line[:, 1, 0, 0], [12.0, 9.0])   # strongest offset
    np.testing.assert_array_equal(per_line[:, 1, 1, 0], [12.0, 0.0])   # strongest central
    np.testing.assert_array_equal(per_line[:, 2, 2, 3], [4.0, 4.0])    # median
    assert features.shape == (2, 3 * SHAPE[0] * SHAPE[1])


def test_rows_are_labelled_on_their_own_bearing_and_judged_by_the_worst():
    rows = Rows(np.zeros((4, *SHAPE)), np.array([0, 0, 1, 1]),
                np.array(["support_right|support_left", "intermediate_right|intermediate_left"] * 2,
                         dtype=object))
    y = np.array([CLASSES.index("inner"), CLASSES.index("normal")])
    location = np.array(["support_left", "support_right"], dtype=object)
    labels = row_labels(rows, y, location)
    assert labels.tolist() == [CLASSES.index("inner"), 0, 0, 0]
    probabilities = np.array([[0.1, 0.8, 0.05, 0.05], [0.9, 0.05, 0.03, 0.02],
                              [0.7, 0.1, 0.1, 0.1], [0.95, 0.02, 0.02, 0.01]])
    scores, extra = verdicts(rows, probabilities, 3)
    assert scores.argmax(axis=1).tolist()[:2] == [CLASSES.index("inner"), 0]
    assert extra["located_at"].tolist() == ["support_right|support_left",
                                            "support_right|support_left", ""]
    np.testing.assert_allclose(extra["faulty_score"], [0.9, 0.3, 0.0])


@pytest.mark.slow
@pytest.mark.parametrize("name, params, auc", [
    ("features-rf", {"representation": "linemap"}, 0.9),
    # 192 training rows are few for a network; its faulty score is the alarm's
    # exceedance, each class's threshold set on 9 healthy validation windows: an AUC
    # of 0.82 here (0.93 on the evidence before the alarm per class).
    ("cnn-linemap", {"linemap_net": {"epochs": 30, "lr": 5e-3}}, 0.78),
])
def test_a_line_map_method_finds_the_faults_and_names_their_bearing(name, params, auc, quick,
                                                                    tmp_path):
    """On the quick sweep (faults at support_right): the faults stand apart from the
    healthy windows (ROC AUC above ``auc``), the verdict names the faulted bearing, the
    run folder reloads."""
    import diagnostics
    from diagnostics.methods import load_method

    method = diagnostics.train(quick, name, out=tmp_path / name, **params)
    assert method.window.target_fs == 25600.0 and method.window.track
    assert method.fit_summary_["train_rows"] > method.fit_summary_["train_windows"]
    report = diagnostics.evaluate(tmp_path / name, quick, split="test")
    assert report["detection"]["auc"] > auc
    predictions = diagnostics.predictions(load_method(tmp_path / name), quick, split="test")
    faulty = predictions.y_pred != CLASSES.index("normal")
    located = predictions.extra["located_at"][faulty]
    assert faulty.any() and all("support_right" in where for where in located)


def test_rows_read_by_worker_processes_are_those_of_the_windows_read_here(quick):
    """A line-map method's worker processes read their own blocks of the shards; the
    rows they give are those of the whole array read in this process."""
    from datagen.dataset import open_dataset
    from diagnostics.methods import make_method
    from diagnostics.representations.windows import load_windows

    method = make_method("features-rf", representation="linemap")
    X, _, meta = load_windows(quick, "test", method.choose_window(open_dataset(quick)))
    here = method.set_execution(1).rows(np.asarray(X), meta)
    blocks = len(X.block_ranges(2 * 25600 * 3))
    assert blocks > 2
    there = method.set_execution(2).rows(X, meta, block_samples=2 * 25600 * 3)
    np.testing.assert_array_equal(there.maps, here.maps)
    np.testing.assert_array_equal(there.window, here.window)
    assert list(there.positions) == list(here.positions)
