"""The demo as ``make demo`` runs it (``diagnostics demo`` on the packaged demo sweep,
seed 0; under a minute on two free cores): every method recalls at least 90 % of the
test split's inner-race windows and calls at most 10 % of its healthy windows faulty,
and the demo ends by saying where its outputs are and what to run next."""
import json
from pathlib import Path

import pytest

import datagen
from datagen import config_dir
from datagen.generation.sweep import load_sweep, plan
from diagnostics.cli import main
from diagnostics.cli import DEMO_METHODS

pytestmark = pytest.mark.slow


def test_the_demo_shows_every_method_finding_the_inner_race_faults(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for name in DEMO_METHODS:
        report = json.loads((out / "runs" / name / "eval-test" / "metrics.json").read_text())
        alarms = report["alarms"]["windows"]
        assert (report["split"], report["dataset_name"]) == ("test", "demo")
        assert alarms["inner_recall"] >= 0.9, (name, alarms)
        assert alarms["normal_false_alarm_rate"] <= 0.1, (name, alarms)
        line = next(line for line in printed.splitlines() if line.startswith(f"  {name} "))
        assert f"{100 * alarms['inner_recall']:.1f}%" in line
        assert f"{100 * alarms['normal_false_alarm_rate']:.1f}%" in line
    assert (out / "report.html").is_file()
    assert json.loads((out / "dataset" / "manifest.json").read_text())["seed"] == 0
    assert f"the outputs are in {out}" in printed
    suggested = next(line.split() for line in printed.splitlines()
                     if f"predict {out / 'runs' / 'cnn'} {out / 'dataset'}" in line)
    assert Path(suggested[0]).name == "diagnostics" and Path(suggested[0]).is_file()


def test_the_demo_seed_seeds_the_sweep_too(tmp_path, monkeypatch):
    """--seed N draws the demo's runs from N as well as every method's choices, so that
    the spread over seeds is over both; the sweep is the packaged demo one."""
    class Generated(Exception):
        pass

    calls = []

    def generate(config, out, **options):
        calls.append((config, options))
        raise Generated

    monkeypatch.setattr(datagen, "generate", generate)
    with pytest.raises(Generated):
        main(["demo", "--out", str(tmp_path / "demo"), "--seed", "3", "--no-progress"])
    (config, options), = calls
    assert config == config_dir() / "demo.toml"
    assert (options["seed"], options["progress"]) == (3, False)
    plans = [plan(load_sweep(config, seed=seed)).runs for seed in (0, 3)]
    assert [r.group for r in plans[0]] == [r.group for r in plans[1]]
    assert [r.params["fault.phase_deg"] for r in plans[0]] != \
        [r.params["fault.phase_deg"] for r in plans[1]]
