"""Behaviour pinned across refactorings: every demo method, trained on the quick sweep as
the test fixture trains it (the CNN for 4 epochs), and the line-map variants of the
forest (configs/bench/linemap.toml), predict for each test window what they
predicted when tests/data/quick_predictions.json was recorded: at least AGREEMENT of
the windows the same class, at least AGREEMENT of the faulty scores (what the
calibrated alarm thresholds) within SCORE_RTOL and the run's SCORE_ATOL of the
recorded one, and the alarm's thresholds (one per fault class) within the same tolerance.
On the platform they were recorded on (``recorded_on``) every prediction and faulty
score (as recorded, to 6 significant digits) must be the same. The samples themselves
are pinned by tests/test_steady_samples.py; how to record both again:
tests/fingerprints.py.
"""
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from diagnostics.cli import main
from diagnostics.methods import METHODS

from fingerprints import DATA, RECORDING, platform

pytestmark = pytest.mark.slow
RECORD = DATA / "quick_predictions.json"
# One window in 50 may change its class from one CPU to another (a window near the
# alarm's threshold, or a tree's split).
AGREEMENT = 0.98
# The faulty scores and the alarm's threshold move by float rounding: those of numpy
# and scikit-learn by nothing seen (AVX2 kernels against AVX-512), a network's, whose
# training sums in another order on another CPU or number of threads, by up to 2.4e-3
# (the cnn trained on 16 threads against 2, on the same CPU).
SCORE_RTOL = 1e-3
SCORE_ATOL = {"cnn": 1e-2, "cnn-linemap": 1e-2}     # the others: 1e-3
# Variants beside the registered methods at their defaults: (method, train flags).
LINEMAP = ["--config", str(Path(__file__).parent.parent / "configs" / "bench" / "linemap.toml")]
VARIANTS = {"features-rf-linemap": ("features-rf", LINEMAP)}
RUNS = [*METHODS, *VARIANTS]


def recorded() -> dict:
    return json.loads(RECORD.read_text()) if RECORD.is_file() else {"runs": {}}


@pytest.fixture(scope="module")
def variants(quick, tmp_path_factory):
    """The VARIANTS trained on the quick dataset and evaluated on its test split."""
    runs = tmp_path_factory.mktemp("variants")
    for name, (method, flags) in VARIANTS.items():
        assert main(["train", str(quick), "--method", method, "--out", str(runs / name),
                     *flags]) == 0
        assert main(["evaluate", str(runs / name), str(quick), "--out",
                     str(runs / name / "eval")]) == 0
    return runs


def fingerprint(rundir: Path) -> dict:
    """A run's alarm thresholds and, per test window (record_id:window_start), its
    predicted class and faulty score; the numbers to 6 significant digits."""
    frame = pd.read_csv(rundir / "eval" / "predictions.csv")
    alarm = json.loads((rundir / "method.json").read_text())["alarm"]
    return {"alarm_thresholds": {c: float(f"{t:.6g}") for c, t in alarm["thresholds"].items()},
            "windows": [f"{r}:{s}" for r, s in zip(frame["record_id"], frame["window_start"])],
            "predicted": frame["predicted"].tolist(),
            "faulty_score": [float(f"{v:.6g}") for v in frame["faulty_score"]]}


def test_every_recorded_method_is_still_registered():
    assert {name for name in recorded()["runs"] if name not in VARIANTS} <= set(METHODS)


@pytest.mark.parametrize("name", RUNS)
def test_the_quick_methods_predict_what_they_predicted(name, request):
    runs = request.getfixturevalue("variants" if name in VARIANTS else "trained")
    now = fingerprint(runs / name)
    if RECORDING:
        record = recorded()
        record["recorded_on"] = platform()
        record["runs"][name] = now
        RECORD.write_text(json.dumps(record, indent=0) + "\n")
        pytest.skip(f"recorded {name} in {RECORD}")
    then = recorded()["runs"][name]
    assert now["windows"] == then["windows"]
    atol = SCORE_ATOL.get(name, 1e-3)
    assert now["alarm_thresholds"].keys() == then["alarm_thresholds"].keys()
    assert np.allclose(list(now["alarm_thresholds"].values()),
                       list(then["alarm_thresholds"].values()), rtol=SCORE_RTOL,
                       atol=atol), f"{name}: alarm thresholds {now['alarm_thresholds']}"
    same = np.mean(np.array(now["predicted"]) == np.array(then["predicted"]))
    assert same >= AGREEMENT, f"{name}: {same:.1%} of the windows predicted as recorded"
    close = np.mean(np.isclose(now["faulty_score"], then["faulty_score"], rtol=SCORE_RTOL,
                               atol=atol))
    assert close >= AGREEMENT, f"{name}: {close:.1%} of the faulty scores as recorded"


@pytest.mark.parametrize("name", RUNS)
def test_where_they_were_recorded_every_prediction_is_the_same(name, request):
    record = recorded()
    if platform() != record["recorded_on"]:
        pytest.skip(f"recorded on {record['recorded_on']}, this is {platform()}")
    runs = request.getfixturevalue("variants" if name in VARIANTS else "trained")
    assert fingerprint(runs / name) == record["runs"][name]
