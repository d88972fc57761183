"""The feature baselines: time-domain statistics and envelope amplitudes at the
characteristic lines of every bearing of the machine
(:mod:`diagnostics.representations.window_features`), into a random forest
(``features-rf``) or a logistic regression (``features-linear``)."""
from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
import sys
import zipfile
import zlib

import numpy as np
import pandas as pd

from datagen.dataset import CLASSES, DatasetInfo, first_line, write_atomic
from datagen.reading import MAX_JSON_BYTES, parse_json
from datagen.validation import Field

from ..errors import ArgumentError, MethodError
from ..representations.windows import BLOCK_SAMPLES, WindowSpec, iter_blocks
from ..runfolder import relist
from .base import Method
from .linemap import LINEMAP, LineMaps, linemap_params

PIPELINE_FILE = "pipeline.skops"
PICKLE_FILE = "pipeline.joblib"      # how runs were saved before: a pickle, never loaded
FEATURES_MODULE = "diagnostics.representations.window_features"
# Where the feature transformers were before the package was laid out by stage: a
# pipeline saved then names its types there, and is read with that name bound to
# FEATURES_MODULE (former_names).
FORMER_FEATURES_MODULE = "diagnostics.features"
# The types of a fitted pipeline that skops does not trust by itself: loading refuses
# any other (a file holding anything else runs no code, it is an error).
TRUSTED_TYPES = [*(f"{module}.{name}" for module in (FEATURES_MODULE, FORMER_FEATURES_MODULE)
                   for name in ("TimeFeatures", "EnvelopeOrderFeatures")),
                 "sklearn.tree._tree.Tree"]
# What a pipeline file may decode to, and its schema.json (a forest's: a few MB).
MAX_PIPELINE_BYTES = 2 << 30
SCHEMA_FILE = "schema.json"


def _check_time_features(where: str, names):
    from ..representations.window_features import check_time_features
    try:
        check_time_features(names)
    except ValueError as err:
        raise ArgumentError(str(err)) from None
    return names


class FeatureMethod(LineMaps, Method):
    """Parameters: ``seed``; ``representation``: ``classic``, time-domain statistics
    (``time_features``: default all of features.TIME_FEATURES) and envelope amplitudes
    at every bearing's lines, one row a window, or ``linemap``, each bearing's line map
    (diagnostics.representations.linemaps) on every channel, one row a (window, channel,
    bearing), judged bearing by bearing, the machine by its worst
    (diagnostics.representations.bearingwise);
    ``detectability`` and ``detectable_db``: what a line-map training does with faults
    that add less than detectable_db (dB, against the healthy record and its noise:
    runs.parquet's fault_contribution_db where the dataset has it) to their record.
    Fitted: ``pipeline_``, a scikit-learn Pipeline (features, then the classifier).
    The features of each block of windows are computed in worker processes (or on
    Dask), the classifier on all of them here: the same as the pipeline on every window
    at once, with memory flat in the split's size."""

    KIND = ""
    PARALLEL = True
    PARAMS = {**Method.PARAMS,
              "time_features": Field(check=lambda where, v: None if v is None
                                     else _check_time_features(where, v), default=None,
                                     doc="time-domain statistics (default all)"),
              **linemap_params(("classic", LINEMAP), "classic")}

    def choose_window(self, dataset: DatasetInfo) -> WindowSpec:
        return self.linemap_window(dataset) if self.linemap else super().choose_window(dataset)

    def _fit(self, X, y, meta, validation=None):
        if self.linemap:
            return self._fit_linemap(X, y, meta, validation)
        from ..representations.window_features import TIME_FEATURES, make_pipeline, window_frame
        self.pipeline_ = make_pipeline(self.KIND, seed=self.seed,
                                       time_features=self.time_features or TIME_FEATURES)
        block, rows = next(iter_blocks(X, meta, block_samples=1))    # one record: the layout
        self.pipeline_.named_steps["features"].fit(window_frame(block, rows))
        self.pipeline_[1:].fit(self._feature_matrix(X, meta), y)
        self.fit_summary_ = {"train_windows": int(len(y))}
        if validation is not None:
            X_val, y_val, meta_val = validation
            accuracy = float(np.mean(self.predict(X_val, meta_val) == y_val))
            self.fit_summary_.update(val_windows=int(len(y_val)), val_accuracy=accuracy)
        return self

    def _features(self, X: np.ndarray, meta) -> np.ndarray:
        """(k, n_features) of windows X (k, c, length): the fitted feature step."""
        from ..representations.window_features import window_frame
        return self.pipeline_.named_steps["features"].transform(window_frame(X, meta))

    def _feature_matrix(self, X, meta) -> np.ndarray:
        """The features of every window of X, block by block, in order."""
        return np.concatenate(self.map_blocks("_features", X, meta))

    def decide(self, X, meta, block_samples=BLOCK_SAMPLES):
        if self.linemap:
            rows = self.rows(X, meta, block_samples)
            probabilities = np.zeros((len(rows.window), len(CLASSES)))
            if len(rows.window):
                probabilities[:, self.pipeline_.classes_] = \
                    self.pipeline_[1:].predict_proba(rows.features)
            scores, extra = self.verdicts(rows, probabilities, len(meta))
            return scores, self.with_faulty_score(scores, extra)
        scores = np.zeros((len(meta), len(CLASSES)))
        scores[:, self.pipeline_.classes_] = self.pipeline_[1:].predict_proba(
            np.concatenate(self.map_blocks("_features", X, meta, block_samples)))
        return scores, self.with_faulty_score(scores, pd.DataFrame(index=range(len(scores))))

    def _fit_linemap(self, X, y, meta, validation):
        from sklearn.pipeline import Pipeline
        from ..representations.window_features import classifier_steps
        rows, labels, keep = self.training_rows(X, y, meta)
        self.pipeline_ = Pipeline([("features", "passthrough"),
                                   *classifier_steps(self.KIND, self.seed)])
        self.pipeline_.fit(rows.features[keep], labels[keep])
        self.fit_summary_ = self.rows_summary(y, keep)
        if validation is not None:
            X_val, y_val, meta_val = validation
            accuracy = float(np.mean(self.predict(X_val, meta_val) == y_val))
            self.fit_summary_.update(val_windows=int(len(y_val)), val_accuracy=accuracy)
        return self

    def run_files(self):
        return (PIPELINE_FILE,)

    def save_files(self, rundir):
        import skops.io
        write_atomic(rundir / PIPELINE_FILE, skops.io.dumps(self.pipeline_))

    def load_state(self, state, rundir):
        self.pipeline_ = load_pipeline(Path(rundir))


@contextmanager
def former_names():
    """FORMER_FEATURES_MODULE bound to FEATURES_MODULE while a saved pipeline is read."""
    from ..representations import window_features
    added = FORMER_FEATURES_MODULE not in sys.modules
    if added:
        sys.modules[FORMER_FEATURES_MODULE] = window_features
    try:
        yield
    finally:
        if added:
            del sys.modules[FORMER_FEATURES_MODULE]


def load_pipeline(rundir: Path):
    """The fitted Pipeline of a run folder, read with skops from the types it trusts:
    a file holding any other type, or not a Pipeline, is a MethodError, and so is a
    pickle (which would run code as it loads)."""
    import skops.io
    from sklearn.pipeline import Pipeline

    path = rundir / PIPELINE_FILE
    if not path.is_file():
        if (rundir / PICKLE_FILE).is_file():
            raise MethodError(f"{rundir / PICKLE_FILE}: a pickle, which runs code as it loads; "
                              f"it is not read. If you trust it: diagnostics trust-pickle "
                              f"{rundir} (converts it to {PIPELINE_FILE})")
        raise MethodError(f"{path}: missing (an incomplete run folder)")
    _check_archive(path)
    try:
        untrusted = [t for t in skops.io.get_untrusted_types(file=path) if t not in TRUSTED_TYPES]
        if untrusted:
            raise MethodError(f"{path}: holds {', '.join(untrusted[:3])}, which a fitted "
                              "feature pipeline does not; not loaded")
        with former_names():
            pipeline = skops.io.load(path, trusted=TRUSTED_TYPES)
    except MethodError:
        raise
    except Exception as err:       # a damaged file fails in many ways: name it, once
        raise MethodError(f"{path}: unreadable ({type(err).__name__}: {first_line(err)})") \
            from None
    if not isinstance(pipeline, Pipeline) or "features" not in pipeline.named_steps:
        raise MethodError(f"{path}: holds a {type(pipeline).__name__}, not a fitted feature "
                          "pipeline")
    _check_classes(path, getattr(pipeline, "classes_", None))
    return pipeline


def _check_archive(path: Path) -> None:
    """A skops file sized before skops reads it: the bytes its members declare (what
    zipfile decompresses them to at most) within MAX_PIPELINE_BYTES, its schema.json
    within the JSON limits of size and nesting."""
    try:
        with zipfile.ZipFile(path) as archive:
            declared = sum(member.file_size for member in archive.infolist())
            if declared > MAX_PIPELINE_BYTES:
                raise MethodError(f"{path}: decodes to {declared} bytes, above the "
                                  f"{MAX_PIPELINE_BYTES} a fitted pipeline may take")
            schema = archive.getinfo(SCHEMA_FILE)
            if schema.file_size > MAX_JSON_BYTES:
                raise MethodError(f"{path}: its {SCHEMA_FILE} decodes to {schema.file_size} "
                                  f"bytes, above the limit of {MAX_JSON_BYTES}")
            parse_json(archive.read(schema))
    except MethodError:
        raise
    except (zipfile.BadZipFile, KeyError, ValueError, OSError, EOFError, zlib.error) as err:
        raise MethodError(f"{path}: unreadable ({type(err).__name__}: {first_line(err)})") \
            from None


def _check_classes(path: Path, classes) -> None:
    """The classifier's classes_: labels 0 to len(CLASSES) - 1, ascending, as
    scikit-learn fits them (np.unique): permuted, each score would be read as another
    class's."""
    labels = np.asarray(classes) if classes is not None else np.zeros(0)
    if not (labels.ndim == 1 and labels.size and labels.dtype.kind in "iu"
            and bool(np.all(np.diff(labels) > 0))
            and 0 <= labels.min() and labels.max() < len(CLASSES)):
        raise MethodError(f"{path}: the classifier's classes_ = {str(classes)[:60]}: expected "
                          f"ascending distinct labels 0 to {len(CLASSES) - 1} "
                          f"({', '.join(CLASSES)}), as scikit-learn fits them")


def trust_pickle(rundir: Path) -> Path:
    """Convert a run folder's pickled pipeline (pipeline.joblib, which runs code as it
    loads: only for a file its user trusts) to pipeline.skops; returns the new file."""
    import joblib
    import skops.io
    from sklearn.pipeline import Pipeline

    source, target = rundir / PICKLE_FILE, rundir / PIPELINE_FILE
    if not source.is_file():
        raise MethodError(f"{source}: no such file")
    if target.exists() or target.is_symlink():
        raise MethodError(f"{target}: exists already; not replaced (remove it to convert "
                          f"{PICKLE_FILE} in its place)")
    try:
        with former_names():
            pipeline = joblib.load(source)
    except Exception as err:        # a damaged pickle fails in many ways: name it, once
        raise MethodError(f"{source}: not a readable pickle ({type(err).__name__}: "
                          f"{first_line(err)})") from None
    if not isinstance(pipeline, Pipeline):
        raise MethodError(f"{source}: holds a {type(pipeline).__name__}, not a pipeline")
    _check_classes(source, getattr(pipeline, "classes_", None))
    write_atomic(target, skops.io.dumps(pipeline))
    relist(rundir, PIPELINE_FILE)
    source.unlink()
    return target


class RandomForestMethod(FeatureMethod):
    name = "features-rf"
    KIND = "rf"


class LinearMethod(FeatureMethod):
    name = "features-linear"
    KIND = "linear"
