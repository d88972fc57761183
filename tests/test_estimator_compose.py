"""A registered method composes as a scikit-learn estimator: fit sets its calibrated
alarm from the validation windows it is given, fitted state is absent before fit, and
through the documented adapter (diagnostics.methods.adapter) it enters a Pipeline and
cross_val_score."""
import numpy as np
import pytest
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import cross_val_score
from sklearn.pipeline import Pipeline
from sklearn.utils.validation import check_is_fitted

from datagen.dataset import CLASSES, open_dataset
from diagnostics.errors import ArgumentError
from diagnostics.methods import make_method
from diagnostics.methods.adapter import WindowClassifier, window_table
from diagnostics.methods.alarm import Alarm
from diagnostics.representations.windows import load_windows

NORMAL = CLASSES.index("normal")
pytestmark = pytest.mark.filterwarnings("ignore::diagnostics.errors.AlarmWarning")


@pytest.fixture(scope="module")
def splits(quick):
    method = make_method("features-linear")
    window = method.choose_window(open_dataset(quick))
    out = {}
    for split in ("train", "val", "test"):
        X, y, meta = load_windows(quick, split, window)
        out[split] = (np.asarray(X), y, meta)
    return out


def test_fit_with_a_false_alarm_rate_sets_the_calibrated_alarm(splits):
    method = make_method("features-linear", false_alarm_rate=0.2, false_alarm_delta=0.2)
    with pytest.raises(NotFittedError):
        check_is_fitted(method)
    assert not hasattr(method, "alarm_")
    method.fit(*splits["train"], validation=splits["val"])
    check_is_fitted(method)
    alarm = method.alarm_
    assert isinstance(alarm, Alarm) and set(alarm.thresholds) == set(CLASSES) - {"normal"}
    assert (alarm.false_alarm_rate, alarm.delta) == (0.2, 0.2)
    assert alarm.n_healthy == int((splits["val"][1] == NORMAL).sum())
    X, _, meta = splits["test"]
    scores, extra = method.decide(X, meta)
    exceedance = alarm.exceedance(method.evidence(scores))
    predicted = method.predict(X, meta)
    np.testing.assert_array_equal(predicted != NORMAL, exceedance.max(axis=1) > 0)
    np.testing.assert_array_equal(extra["faulty_score"] > 0, exceedance.max(axis=1) > 0)
    # Without a rate, or without validation windows, the largest class score decides.
    plain = make_method("features-linear", false_alarm_rate="none").fit(
        *splits["train"], validation=splits["val"])
    assert plain.alarm_ is None
    np.testing.assert_array_equal(plain.predict(X, meta), scores.argmax(axis=1))


def test_a_registered_method_enters_a_pipeline_and_cross_val_score(splits):
    X, y, meta = splits["train"]
    table = window_table(X, meta)
    model = Pipeline([("method", WindowClassifier(make_method("features-linear")))])
    model.set_params(method__method__seed=3)
    assert model.get_params()["method__method__seed"] == 3
    scores = cross_val_score(model, table, y, cv=2)
    assert scores.shape == (2,) and (scores > 0.5).all()
    fitted = model.fit(table, y)["method"].method_
    assert fitted.seed == 3 and fitted.alarm_ is not None


def test_nested_settings_are_reachable_as_step_params():
    """A table parameter's keys (the CNN's train table) are parameters of their own,
    as scikit-learn names nested settings, from a Pipeline down."""
    model = Pipeline([("method", WindowClassifier(make_method("cnn")))])
    model.set_params(method__method__train__epochs=2, method__method__train__model__dropout=0.1)
    assert model["method"].method.train == {"epochs": 2, "model": {"dropout": 0.1}}
    assert model.get_params()["method__method__train__epochs"] == 2
    with pytest.raises(ArgumentError, match="seed is not a table parameter"):
        make_method("cnn").set_params(seed__x=1)


def test_every_method_shows_its_parameters_in_its_signature():
    """help(), an IDE's call tips and inspect see each parameter with its default."""
    import inspect

    from diagnostics.methods import METHODS
    for kind in METHODS.values():
        signature = inspect.signature(kind)
        assert list(signature.parameters) == ["window", *kind.PARAMS]
        assert all(signature.parameters[name].default == spec.default
                   for name, spec in kind.PARAMS.items())
