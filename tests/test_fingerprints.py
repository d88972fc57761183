"""Behaviour pinned across refactorings: every demo method, trained on the quick sweep as
the test fixture trains it (the CNN for 4 epochs), predicts the same class for every
test window as it did when tests/data/demo_predictions.json was recorded. The record
was taken before the packages were reorganized (commit 28cbfdd), held through the
reorganization, and was taken again when every method's healthy-or-not decision became
the calibrated alarm (a threshold for a 5 % false-alarm rate on the validation
split's healthy windows), which changes predictions by design. The samples themselves
are pinned by tests/test_steady_samples.py.

numba and torch compile for the CPU they run on, so the predictions are compared
only on the CPU family and versions they were recorded with (``recorded_on``).
"""
import json
from pathlib import Path

import llvmlite.binding as llvm
import numba
import pandas as pd
import pytest

from diagnostics.methods import METHODS

pytestmark = pytest.mark.slow
RECORDED = json.loads((Path(__file__).parent / "data" / "demo_predictions.json").read_text())


def platform() -> dict:
    import torch
    return {"cpu": llvm.get_host_cpu_name(), "numba": numba.__version__,
            "torch": torch.__version__}


def test_every_recorded_method_is_still_registered():
    assert set(RECORDED["predictions"]) <= set(METHODS)


@pytest.mark.parametrize("name", sorted(RECORDED["predictions"]))
def test_the_demo_methods_predict_what_they_predicted(name, trained):
    if platform() != RECORDED["recorded_on"]:
        pytest.skip(f"predictions recorded on {RECORDED['recorded_on']}, this is {platform()}")
    frame = pd.read_csv(trained / name / "eval" / "predictions.csv")
    now = [f"{r}:{s}:{p}" for r, s, p in zip(frame["record_id"], frame["window_start"],
                                              frame["predicted"])]
    assert now == RECORDED["predictions"][name]
