"""Methods see inputs only: whatever a registered method is given to fit, decide or
adapt, and whatever it reads of the dataset to choose its window, holds no fault
column; the evaluation alone holds the truth."""
import numpy as np
import pytest

import diagnostics
from datagen.dataset import DatasetInfo
from diagnostics.methods import METHODS
from diagnostics.representations.windows import INPUT_COLUMNS, WindowArray

pytestmark = pytest.mark.slow
# What the records hold that no method may read at decide time.
TRUTH = {"fault_type", "fault_location", "bearing_model", "fault_width_mm", "fault_depth_mm",
         "fault_phase_deg", "bpfi_hz", "bpfo_hz", "bsf_hz", "ftf_hz", "fvc_hz", "bpfi_order",
         "bpfo_order", "bsf_order", "ftf_order", "fvc_order", "bpfi_eff_hz", "bpfo_eff_hz",
         "bsf_eff_hz", "ftf_eff_hz", "record_id", "run_id", "split", "snr_db", "noise_kind",
         "noise_seed", "machine_id", "load"}
# What a method may read of the dataset to choose its window (rates, lengths, speeds).
WINDOW_CHOICE = {"fs", "n_samples", "hp_speed_hz"}


class Spy:
    """Records the columns of every meta table and WindowArray a method is given."""

    def __init__(self, method):
        self.seen = {"fit": set(), "decide": set(), "window": set()}
        self.fitting = False
        for name in ("fit", "decide"):
            original = getattr(method, name)

            def spied(X, y_or_meta, *rest, _original=original, _name=name, **kw):
                if _name == "fit":
                    self.note("fit", X, rest[0])
                    if kw.get("validation") is not None:
                        X_val, _, meta_val = kw["validation"]
                        self.note("fit", X_val, meta_val)
                    self.fitting = True
                    try:
                        return _original(X, y_or_meta, *rest, **kw)
                    finally:
                        self.fitting = False
                if not self.fitting:      # a fit may score its own labelled windows
                    self.note("decide", X, y_or_meta)
                return _original(X, y_or_meta, *rest, **kw)
            setattr(method, name, spied)

    def note(self, stage, X, meta):
        self.seen[stage] |= set(meta.columns)
        if isinstance(X, WindowArray):
            self.seen[stage] |= set(X.records.columns) - {"label", "n_windows"}
            if stage == "decide":
                assert (X.records["label"] == -1).all(), "labels given to decide"


def _variants():
    """Every registered method at its defaults, and on line maps where it reads them."""
    for name, kind in METHODS.items():
        quick_params = {"train": {"epochs": 1}} if "train" in kind.PARAMS else {}
        if "linemap_net" in kind.PARAMS:
            quick_params = {"linemap_net": {"epochs": 2}}
        yield pytest.param(name, quick_params, id=name)
        if "linemap" in (getattr(kind.PARAMS.get("representation"), "choices", None) or ()):
            yield pytest.param(name, {"representation": "linemap"}, id=f"{name}-linemap")


@pytest.mark.parametrize("name, params", list(_variants()))
def test_a_method_sees_inputs_only(name, params, quick, monkeypatch, tmp_path):
    method = diagnostics.make_method(name, **params)
    spy = Spy(method)
    read = DatasetInfo.read

    def spied_read(self, columns=None, *args, **kwargs):
        spy.seen["window"] |= set(columns or self.scalar_names)
        return read(self, columns, *args, **kwargs)
    monkeypatch.setattr(DatasetInfo, "read", spied_read)
    diagnostics.train(quick, method)
    monkeypatch.setattr(DatasetInfo, "read", read)
    report = diagnostics.evaluate(method, quick, split="test")
    assert report["windows"]["overall"]["n"] > 0
    allowed = set(INPUT_COLUMNS) | {"fs"}
    assert spy.seen["decide"] and spy.seen["decide"] <= allowed, spy.seen["decide"] - allowed
    assert spy.seen["fit"] <= allowed | set(method.fit_labels()), spy.seen["fit"] - allowed
    assert not (spy.seen["window"] & TRUTH), spy.seen["window"] & TRUTH
    assert spy.seen["window"] <= WINDOW_CHOICE


def test_adaptation_sees_inputs_only(trained, quick, monkeypatch, tmp_path):
    """The CNN's adaptation to a target machine reads its windows, not their labels."""
    seen = []
    kind = METHODS["cnn"]
    original = kind.adapt

    def spied(self, X, meta):
        seen.append((set(meta.columns), set(X.records.columns), set(X.records["label"])))
        return original(self, X, meta)
    monkeypatch.setattr(kind, "adapt", spied)
    diagnostics.api.adapt(trained / "cnn", quick, tmp_path / "adapted", split="test")
    (meta_columns, record_columns, labels), = seen
    assert meta_columns <= set(INPUT_COLUMNS) and labels == {-1}
    assert not (record_columns & TRUTH), record_columns & TRUTH


def test_the_evaluation_still_holds_the_truth(trained, quick):
    """The truth reaches the figures: the evaluation scores predictions against it."""
    report = diagnostics.evaluate(trained / "envelope", quick, split="test")
    assert report["bpfi"]["n_inner_windows"] > 0 and 0 < report["windows"]["overall"]["n"]
    assert np.isfinite(report["windows"]["overall"]["accuracy"])
