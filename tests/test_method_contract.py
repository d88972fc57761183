"""The estimator contract every registered method keeps, and a new method added as
docs/diagnose.md shows (a k-nearest-neighbours classifier on the envelope features)."""
import inspect
import textwrap
from pathlib import Path

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.neighbors import KNeighborsClassifier

import diagnostics
from datagen.dataset import CLASSES, open_dataset
from diagnostics.errors import ArgumentError
from diagnostics.representations.window_features import EnvelopeOrderFeatures, window_frame
from diagnostics.methods import METHODS, load_method
from diagnostics.methods.base import Method
from datagen.validation import Field

pytestmark = pytest.mark.slow
GUIDE = Path(__file__).resolve().parent.parent / "docs" / "diagnose.md"


def check_k(where, value):
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ArgumentError(f"{where} = {value!r}: expected an integer >= 1")
    return value


class KNNMethod(Method):
    """k nearest neighbours on the envelope amplitudes at every bearing's lines."""

    name = "envelope-knn"
    PARAMS = {**Method.PARAMS, "k": Field(check=check_k, default=5, doc="neighbours that vote")}

    def _fit(self, X, y, meta, validation=None):
        frame = window_frame(np.asarray(X), meta)
        self.features_ = EnvelopeOrderFeatures().fit(frame)
        self.knn_ = KNeighborsClassifier(self.k).fit(
            self.features_.transform(frame), y)
        self.fit_summary_ = {"train_windows": len(y)}

    def _decide(self, X, meta):
        scores = np.zeros((len(X), len(CLASSES)))
        features = self.features_.transform(window_frame(X, meta))
        scores[:, self.knn_.classes_] = self.knn_.predict_proba(features)
        return scores, None


def test_the_diagnose_guide_shows_this_example_as_it_runs():
    text = GUIDE.read_text()
    for piece in (check_k, KNNMethod):     # a code block of the guide: indented by 4
        assert textwrap.indent(inspect.getsource(piece), "    ") in text, \
            f"{GUIDE.name} lacks {piece.__name__} as tested"


@pytest.mark.parametrize("name", list(METHODS))
def test_every_registered_method_keeps_the_estimator_contract(name, trained, quick, tmp_path):
    kind = METHODS[name]
    assert set(kind().get_params()) == {"window", *kind.PARAMS}
    with pytest.raises(ArgumentError, match="unknown parameter"):
        kind(no_such_parameter=1)
    method = load_method(trained / name)
    # Parameters are attributes: scikit-learn clones a method as it clones an estimator.
    copy = clone(method)
    assert type(copy) is kind and copy.get_params() == method.get_params()
    assert not any(key.endswith("_") and not key.startswith("_") for key in vars(copy))
    assert copy.set_params(seed=method.seed + 1).seed == method.seed + 1
    assert clone(method).seed == method.seed
    with pytest.raises(ArgumentError, match="seed = -1"):
        copy.set_params(seed=-1)
    X, y, meta = diagnostics.load_windows(quick, "test", method.window_for(open_dataset(quick)))
    scores = method.decision_function(X, meta)
    assert scores.shape == (len(y), len(CLASSES)) and np.isfinite(scores).all()
    scores_again, extra = method.decide(X, meta)
    np.testing.assert_array_equal(method.predict(X, meta), method.labels_of(scores, extra))
    # Healthy or not is the calibrated alarm's: faulty where a class exceeds its threshold.
    assert method.alarm_ is not None
    called = method.predict(X, meta) != CLASSES.index("normal")
    np.testing.assert_array_equal(called, extra["faulty_score"] > 0)
    # Without the alarm ("none", as a TOML writes it) the largest class score decides.
    assert clone(method).set_params(false_alarm_rate="none").false_alarm_rate is None
    with pytest.raises(ArgumentError, match="false_alarm_rate = 1"):
        clone(method).set_params(false_alarm_rate=1)
    np.testing.assert_array_equal(method.decision_function(np.asarray(X), meta), scores)
    method.save(tmp_path / "again", trained_on={})
    np.testing.assert_array_equal(load_method(tmp_path / "again").decision_function(X, meta),
                                  scores)


def test_a_new_method_is_one_class_and_one_registry_line(quick, monkeypatch):
    monkeypatch.setitem(METHODS, KNNMethod.name, KNNMethod)
    method = diagnostics.train(quick, "envelope-knn", k=3)
    assert method.params == {"seed": 0, "false_alarm_rate": 0.05, "false_alarm_delta": 0.1,
                             "k": 3}
    assert method.fit_summary_["train_windows"] > 0
    report = diagnostics.evaluate(method, quick, split="test")
    assert report["method"] == "envelope-knn" and report["windows"]["overall"]["n"] > 0
    assert report["windows"]["overall"]["accuracy"] > 0.5
    with pytest.raises(ArgumentError, match="k = 0"):
        diagnostics.make_method("envelope-knn", k=0)


@pytest.mark.parametrize("name", ["envelope", "features-rf"])
def test_blocks_scored_in_processes_or_on_dask_give_the_same_results(name, trained, quick):
    """--workers and --scheduler move where the blocks of windows are scored, not what
    they score: in this process, in two worker processes, on a Dask LocalCluster."""
    from distributed import Client, LocalCluster

    method = load_method(trained / name)
    X, _, meta = diagnostics.load_windows(quick, "test", method.window_for(open_dataset(quick)))
    here = method.set_execution(workers=1).decision_function(X, meta)
    block = 4 * int(np.prod(X.shape[1:]))          # four windows a block: many blocks
    processes = method.set_execution(workers=2).decide(X, meta, block_samples=block)[0]
    np.testing.assert_array_equal(processes, here)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        on_dask = method.set_execution(client=client).decide(X, meta, block_samples=block)[0]
    np.testing.assert_array_equal(on_dask, here)
