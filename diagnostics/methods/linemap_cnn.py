"""The line-map network: each bearing's line map on every channel, judged bearing by
bearing (:mod:`.linemap`) by a small network of its own
(:mod:`diagnostics.models.linemap_net`), early-stopped on the validation rows. Torch is
imported when the method is fitted or loaded."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from datagen.dataset import CLASSES, DatasetInfo
from datagen.validation import Field

from ..errors import ArgumentError, MethodError
from ..representations.windows import WindowSpec
from .base import Method
from .linemap import DETECTABILITY_PARAMS, LINEMAP, LineMaps


def _check_linemap_net(where: str, value) -> dict:
    from ..models.linemap_net import LineMapError, LineMapNetConfig
    try:
        LineMapNetConfig.from_dict(value if isinstance(value, dict) else {"": value})
    except (LineMapError, TypeError) as err:
        raise ArgumentError(f"{where}: {err}") from None
    return value


def row_weights(labels: np.ndarray) -> list[float]:
    """Per-class weights (CLASSES order) inverse to the rows of each class among
    ``labels`` (rows,), averaging 1 over the rows; a class absent gets 1."""
    counts = np.bincount(labels, minlength=len(CLASSES)).astype(float)
    return [float(counts.sum() / (np.count_nonzero(counts) * c)) if c else 1.0
            for c in counts]


class LineMapNetMethod(LineMaps, Method):
    """Parameters: ``seed``, ``detectability`` and ``detectable_db`` (a training's
    faults below detection, :data:`.linemap.DETECTABILITY_PARAMS`) and ``linemap_net``,
    a table of :class:`diagnostics.models.linemap_net.LineMapNetConfig` keys. Its window
    is a line map's (:meth:`.linemap.LineMaps.linemap_window`). Fitted: ``model_`` and
    ``history_`` (per epoch: losses and accuracies)."""

    name = "cnn-linemap"
    representation = LINEMAP
    PARAMS = {**Method.PARAMS, **DETECTABILITY_PARAMS,
              "linemap_net": Field(check=_check_linemap_net, default={},
                                   doc="diagnostics.models.linemap_net.LineMapNetConfig keys")}

    def choose_window(self, dataset: DatasetInfo) -> WindowSpec:
        return self.linemap_window(dataset)

    def _fit(self, X, y, meta, validation=None):
        from ..models import linemap_net
        if validation is None:
            raise MethodError(f"{self.name}: early-stops on validation windows; none given")
        rows, labels, keep = self.training_rows(X, y, meta)
        val_rows, val_labels, _ = self.training_rows(*validation)
        self.model_, self.history_ = linemap_net.train(
            rows.maps[keep], labels[keep], val_rows.maps, val_labels,
            linemap_net.LineMapNetConfig.from_dict(self.linemap_net), self.seed,
            row_weights(labels[keep]), self.progress)
        best = self.history_["best_epoch"]
        self.fit_summary_ = {**self.rows_summary(y, keep), "best_epoch": best,
                             "epochs": len(self.history_["epochs"]),
                             "val_row_accuracy": self.history_["epochs"][best]["val_accuracy"]}
        return self

    def _decide(self, X, meta):
        from ..models.linemap_net import predict_proba
        from ..representations.bearingwise import block_rows
        rows = block_rows(X, meta)
        return self.verdicts(rows, predict_proba(self.model_, rows.maps), len(X))

    def fitted_state(self):
        return {"history": self.history_}

    def run_files(self):
        from ..models import linemap_net
        return (linemap_net.CONFIG_FILE, linemap_net.WEIGHTS_FILE)

    def save_files(self, rundir):
        from ..models import linemap_net
        linemap_net.save(rundir, self.model_,
                         linemap_net.LineMapNetConfig.from_dict(self.linemap_net))

    def load_state(self, state, rundir):
        from ..models import linemap_net
        try:
            self.model_, _ = linemap_net.load(Path(rundir))
        except linemap_net.LineMapError as err:
            raise MethodError(str(err)) from None
        self.history_ = state.get("history")
