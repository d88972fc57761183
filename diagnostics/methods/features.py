"""The feature baselines: time-domain statistics and envelope amplitudes at the
characteristic lines of every bearing of the machine (:mod:`diagnostics.features`),
into a random forest (``features-rf``) or a logistic regression (``features-linear``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from datagen.dataset import CLASSES, first_line

from ..errors import ArgumentError, MethodError
from .base import SEED, Method, Param

PIPELINE_FILE = "pipeline.joblib"


def _check_time_features(where: str, names):
    from ..features import check_time_features
    try:
        return list(check_time_features(names))
    except ValueError as err:
        raise ArgumentError(str(err)) from None


class FeatureMethod(Method):
    """Parameters: ``seed``, and ``time_features``, the time-domain statistics to use
    (default all of features.TIME_FEATURES). Fitted: ``pipeline_``, a scikit-learn
    Pipeline (features, then the classifier)."""

    KIND = ""
    PARAMS = {"seed": SEED,
              "time_features": Param(None, lambda where, v: None if v is None
                                     else _check_time_features(where, v),
                                     "time-domain statistics (default all)")}

    def fit(self, X, y, meta, validation=None):
        from ..features import TIME_FEATURES, make_pipeline, window_frame
        self.pipeline_ = make_pipeline(self.KIND, seed=self.params["seed"],
                                       time_features=self.params["time_features"]
                                       or TIME_FEATURES)
        self.pipeline_.fit(window_frame(np.asarray(X), meta), y)
        self.fit_summary_ = {"train_windows": int(len(y))}
        if validation is not None:
            X_val, y_val, meta_val = validation
            accuracy = float(np.mean(self.predict(X_val, meta_val) == y_val))
            self.fit_summary_.update(val_windows=int(len(y_val)), val_accuracy=accuracy)
        return self

    def _decide(self, X, meta):
        from ..features import window_frame
        scores = np.zeros((len(X), len(CLASSES)))
        scores[:, self.pipeline_.classes_] = self.pipeline_.predict_proba(window_frame(X, meta))
        return scores, None

    def save_files(self, rundir):
        import joblib
        joblib.dump(self.pipeline_, rundir / PIPELINE_FILE)

    def load_state(self, state, rundir):
        import joblib
        path = Path(rundir) / PIPELINE_FILE
        if not path.is_file():
            raise MethodError(f"{path}: missing (an incomplete run folder)")
        try:
            self.pipeline_ = joblib.load(path)
        except Exception as err:   # unpickling fails in many ways: name the file, once
            raise MethodError(f"{path}: unreadable ({type(err).__name__}: {first_line(err)})") \
                from None


class RandomForestMethod(FeatureMethod):
    name = "features-rf"
    KIND = "rf"


class LinearMethod(FeatureMethod):
    name = "features-linear"
    KIND = "linear"
