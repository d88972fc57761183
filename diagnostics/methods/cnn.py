"""The CNN: a WDCNN on raw windows (:mod:`diagnostics.models.wdcnn`), early-stopped on the
validation windows. Torch is imported when the method is built."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from datagen.dataset import CLASSES, DatasetInfo
from datagen.dsp.measurement import ChainRanges
from datagen.validation import Field

from ..errors import ArgumentError, MethodError
from ..representations.windows import WindowArray, WindowSpec
from .base import Method, balanced_weights


def _check_batch_size(where: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ArgumentError(f"{where} = {value!r}: expected an integer >= 1")
    return value


# The envelope_spectrum front end's order tracking where the window names none.
ENVELOPE_SAMPLES_PER_REV = 256
# A split of more samples than this is read by a worker process by default.
LOADER_SAMPLES = 1 << 27


def _check_loader_workers(where: str, value) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 1:
        raise ArgumentError(f"{where} = {value!r}: expected 0 or 1 (more than one reader "
                            "would share the shards out and change the order of the windows)")
    return value


def _check_flag(where: str, value) -> bool:
    if not isinstance(value, bool):
        raise ArgumentError(f"{where} = {value!r}: expected true or false")
    return value


def _check_train(where: str, value) -> dict:
    from ..models.wdcnn import TrainConfig
    try:
        TrainConfig.from_dict(value)
    except ValueError as err:
        raise ArgumentError(str(err)) from None
    return value


class CNNMethod(Method):
    """Parameters: ``seed``, ``batch_size`` (training windows per batch),
    ``loader_workers`` (1: a process reads the windows while the network trains, 0:
    here, None: 1 for a split of more than LOADER_SAMPLES samples; the same windows in
    the same order either way) and ``train``, a table of
    :class:`diagnostics.models.wdcnn.TrainConfig` keys. The network is tied to its inputs:
    training fixes the channels and the rate it learns at (the train split's own, unless
    the window resamples); with ``[train.model] front_end = "envelope_spectrum"`` it
    reads the windows' squared envelope spectra on an order axis
    (:class:`diagnostics.models.wdcnn.EnvelopeSpectrum`), the windows order-tracked at
    ENVELOPE_SAMPLES_PER_REV samples per revolution unless they name another;
    ``augment_chains``: every training record goes through a measurement chain drawn
    anew each epoch (:func:`diagnostics.representations.windows.with_chains`). The
    line-map network is a method of its own (:mod:`.linemap_cnn`). Fitted: ``model_``
    (the WDCNN) and ``history_`` (per epoch: losses and accuracies)."""

    name = "cnn"
    PARAMS = {**Method.PARAMS,
              "batch_size": Field(check=_check_batch_size, default=64,
                                  doc="training windows per batch"),
              "loader_workers": Field(check=_check_loader_workers, default=None,
                                      doc="processes that read the windows (0: here; None: "
                                          "1 for a split of more than LOADER_SAMPLES)"),
              "augment_chains": Field(check=_check_flag, default=False,
                                      doc="draw a measurement chain per training record and "
                                          "epoch (docs/model.md §10.4)"),
              "train": Field(check=_check_train, default={},
                             doc="diagnostics.models.wdcnn.TrainConfig keys")}
    # One channel (the base's), so that a trained network runs on a machine with a
    # single accelerometer.
    DEFAULT_WINDOW = Method.DEFAULT_WINDOW.replace(normalization="window")

    def _front_end(self) -> str:
        return self.train.get("model", {}).get("front_end", "raw")

    def choose_window(self, dataset: DatasetInfo) -> WindowSpec:
        window = super().choose_window(dataset)
        if self._front_end() == "envelope_spectrum":
            if window.target_fs is not None:
                raise MethodError("cnn: the envelope_spectrum front end reads order-tracked "
                                  "windows; give --samples-per-rev, not --target-fs")
            if window.samples_per_rev is None:
                self.window = window.replace(samples_per_rev=ENVELOPE_SAMPLES_PER_REV)
            return self.window
        if window.target_fs is None and window.samples_per_rev is None:
            rates = dataset.read(columns=["fs"], split="train")["fs"].unique()
            if len(rates) == 0:
                raise MethodError(f"{dataset.root}: no records in split train")
            if len(rates) != 1:
                raise MethodError(f"{dataset.root}: training records at several rates "
                                  f"({', '.join(f'{r:g}' for r in rates)} Hz); set target_fs "
                                  "or samples_per_rev")
            self.window = window.replace(target_fs=float(rates[0]))
        return self.window

    def _batches(self, X, y, meta, shuffle: bool):
        from ..models.torch_data import WindowDataset, array_loader
        size = self.batch_size
        if isinstance(X, WindowArray):
            from torch.utils.data import DataLoader
            chains = ChainRanges() if shuffle and self.augment_chains else None
            data = WindowDataset(X, shuffle=shuffle, seed=self.seed, chains=chains)
            # One worker process reads while the network trains: the same windows in
            # the same order as reading here (its shards, its shuffle seed: worker 0).
            workers = self.loader_workers
            if workers is None:      # a process pays for its start on a large split only
                workers = int(X.shape[0] * X.shape[1] * X.shape[2] > LOADER_SAMPLES)
            return DataLoader(data, batch_size=size, num_workers=workers,
                              persistent_workers=bool(workers),
                              multiprocessing_context="forkserver" if workers else None)
        if shuffle and self.augment_chains:
            raise MethodError("cnn: augment_chains draws chains on the records as they are "
                              "read; train on a dataset, not on windows in memory")
        return array_loader(X, meta["window_fs"].to_numpy(), y, batch_size=size,
                            shuffle=shuffle)

    def _fit(self, X, y, meta, validation=None):
        from ..models.wdcnn import TrainConfig, train_cnn
        if validation is None:
            raise MethodError("cnn: early-stops on validation windows; none given")
        train_cfg = dict(self.train)
        train_cfg.setdefault("seed", self.seed)
        train_cfg.setdefault("progress", self.progress)
        train_cfg.setdefault("class_weights", balanced_weights(y, meta))
        model_cfg = train_cfg.setdefault("model", {})
        model_cfg["in_channels"] = int(X.shape[1])
        if model_cfg.get("front_end") == "envelope_spectrum":
            model_cfg["samples_per_rev"] = float(self.window.samples_per_rev)
        self.model_, self.history_ = train_cnn(self._batches(X, y, meta, True),
                                               self._batches(*validation, False),
                                               TrainConfig.from_dict(train_cfg))
        best = self.history_["best_epoch"]
        self.fit_summary_ = {"best_epoch": best, "epochs": len(self.history_["epochs"]),
                             "val_accuracy": self.history_["epochs"][best]["val_accuracy"]}
        return self

    def adapt(self, X, meta):
        """Batch-norm statistics re-estimated on the windows X (cnn.reestimate_batch_norm);
        their labels are not read."""
        from ..models.wdcnn import reestimate_batch_norm
        reestimate_batch_norm(self.model_, self._batches(X, np.zeros(len(X), np.int64), meta,
                                                         False))
        return self

    def _decide(self, X, meta):
        from ..models.wdcnn import predict_proba
        return predict_proba(self.model_, X), None

    def fitted_state(self):
        return {"history": self.history_}

    def run_files(self):
        from ..models.wdcnn import CHECKPOINT_FILES
        return CHECKPOINT_FILES

    def save_files(self, rundir):
        from ..models.wdcnn import save_checkpoint
        save_checkpoint(rundir, self.model_, {"window": self.window.to_dict()})

    def load_state(self, state, rundir):
        from ..models.wdcnn import CheckpointError, load_checkpoint
        try:
            self.model_, info = load_checkpoint(rundir)
        except CheckpointError as err:
            raise MethodError(str(err)) from None
        self._check_checkpoint(info, Path(rundir) / "model.json")
        self.history_ = state.get("history")

    def _check_checkpoint(self, info: dict, path: Path) -> None:
        """The checkpoint's classes this package's, its window the run's, and its
        network one that reads that window (its channels, its order tracking)."""
        config = self.model_.config
        if info.get("classes") != list(CLASSES) or config.n_classes != len(CLASSES):
            raise MethodError(f"{path}: classes = {str(info.get('classes'))[:80]} for "
                              f"{config.n_classes} outputs: this package scores "
                              f"{', '.join(CLASSES)}, in that order")
        if info.get("window") != self.window.to_dict():
            raise MethodError(f"{path}: window = {str(info.get('window'))[:80]}: not the "
                              "window of method.json; the weights were trained on the one "
                              "model.json names")
        if config.in_channels != len(self.window.channels):
            raise MethodError(f"{path}: a network of {config.in_channels} input channel(s) for "
                              f"a window of {len(self.window.channels)}")
        if config.front_end == "envelope_spectrum" and (
                config.samples_per_rev != self.window.samples_per_rev):
            raise MethodError(f"{path}: a network of envelope spectra at "
                              f"{config.samples_per_rev} samples per revolution for windows at "
                              f"{self.window.samples_per_rev}")
