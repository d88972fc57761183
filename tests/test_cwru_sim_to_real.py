"""docs/measured-data.md's sim-to-real commands, as documented, on the CWRU recordings
shared with the tests: the envelope trained on configs/cwru_like.toml alone (at 12 kHz,
its alarm at the defaults) names the inner race on each of the three inner-race
recordings and calls no window of the normal one faulty. Skips, saying so, without the
recordings ($CWRU_DIR or ../shared/realdata/cwru)."""
import json

import pytest

from datagen.cli.main import main as datagen_main
from diagnostics.cli import main

pytestmark = [pytest.mark.slow,
              pytest.mark.filterwarnings("ignore::diagnostics.errors.AlarmWarning")]
INNER = ("cwru-105", "cwru-169", "cwru-209")
NORMAL = "cwru-97"


@pytest.fixture(scope="module")
def recordings(cwru_dir, tmp_path_factory):
    """{recording: its entry of metrics.json's recordings} of the documented commands."""
    from datagen.config import config_dir
    root = tmp_path_factory.mktemp("s2r")
    assert datagen_main(["import", "cwru", *map(str, sorted(cwru_dir.glob("*.mat"))),
                         "--out", str(root / "cwru")]) == 0
    assert datagen_main(["generate", str(config_dir() / "cwru_like.toml"), "--out",
                         str(root / "cwru_like"), "--no-progress"]) == 0
    assert main(["train", str(root / "cwru_like"), "--method", "envelope", "--target-fs",
                 "12000", "--out", str(root / "envelope"), "--no-progress"]) == 0
    assert main(["evaluate", str(root / "envelope"), str(root / "cwru"), "--out",
                 str(root / "eval")]) == 0
    report = json.loads((root / "eval" / "metrics.json").read_text())
    return {r["recording"]: r for r in report["recordings"]}


@pytest.mark.parametrize("record", INNER)
def test_the_envelope_names_every_inner_race_recording(recordings, record):
    assert recordings[record]["vote"] == "inner", recordings[record]


def test_the_envelope_calls_no_window_of_the_normal_recording_faulty(recordings):
    assert recordings[NORMAL]["faulty_share"] == 0.0, recordings[NORMAL]
