"""Progress bars: every long command draws one on stderr with the rate and the time
left (generate per run, import per recording, train per epoch or block of windows,
evaluate and predict per block of windows), only where stderr is a terminal, and
none with --no-progress."""
import io
import re
import sys

import numpy as np
import pytest

from datagen.cli.main import main as datagen_main
from diagnostics.cli import main as diagnostics_main

from importdata import write_toml_table

# tqdm's closing state: "12/12 [00:01<00:00, 9.50window/s]": done/total [elapsed<left, rate]
BAR = r"(\d+)/\1 \[\d\d:\d\d<\d\d:\d\d, *[\d.]+ ?(s/)?{unit}"


class Terminal(io.StringIO):
    """A stderr that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def run_on(stderr: io.StringIO, main, argv: list, monkeypatch) -> str:
    monkeypatch.setattr(sys, "stderr", stderr)
    assert main([str(a) for a in argv]) == 0
    monkeypatch.undo()
    return stderr.getvalue()


def bars(text: str, unit: str) -> set[int]:
    """The totals of the finished bars of ``unit`` in text."""
    return {int(m.group(1)) for m in re.finditer(BAR.format(unit=unit), text)}


@pytest.mark.slow
@pytest.mark.parametrize("command", ["evaluate", "predict"])
def test_scoring_a_split_shows_its_windows_and_the_time_left(command, trained, quick, tmp_path,
                                                             monkeypatch):
    out = tmp_path / ("eval" if command == "evaluate" else "p.csv")
    argv = [command, trained / "features-rf", quick, "--out", out]
    shown = run_on(Terminal(), diagnostics_main, argv, monkeypatch)
    assert bars(shown, "window"), shown
    for quiet, flags in ((Terminal(), ["--no-progress"]), (io.StringIO(), [])):
        assert not bars(run_on(quiet, diagnostics_main, argv + flags, monkeypatch), "window")


@pytest.mark.slow
def test_training_shows_its_epochs_or_its_windows(quick, tmp_path, monkeypatch):
    cnn = run_on(Terminal(), diagnostics_main, ["train", quick, "--method", "cnn", "--epochs",
                                                "2", "--out", tmp_path / "cnn"], monkeypatch)
    assert bars(cnn, "epoch") == {2}, cnn
    envelope = run_on(Terminal(), diagnostics_main, ["train", quick, "--method", "envelope",
                                                     "--out", tmp_path / "env"], monkeypatch)
    assert bars(envelope, "window"), envelope
    quiet = run_on(Terminal(), diagnostics_main, ["train", quick, "--method", "envelope",
                                                  "--out", tmp_path / "env", "--overwrite",
                                                  "--no-progress"], monkeypatch)
    assert not bars(quiet, "window")


def test_an_import_shows_its_recordings(tmp_path, monkeypatch):
    rows = []
    for k in range(3):
        np.save(tmp_path / f"r{k}.npy", np.random.default_rng(k).normal(size=(4000, 1)))
        rows.append({"file": f"r{k}.npy", "fault_type": "normal"})
    table = write_toml_table(tmp_path / "labels.toml", rows, defaults={
        "fs_hz": 4000.0, "unit": "g", "speed_hz": 20.0, "channels": {"acc_a": "[0]"},
        "bearings": {"drive_end": "6205-2RS"}})
    shown = run_on(Terminal(), datagen_main, ["import", "table", table, "--out",
                                              tmp_path / "a"], monkeypatch)
    assert bars(shown, "recording") == {3}, shown
    quiet = run_on(Terminal(), datagen_main, ["import", "table", table, "--out", tmp_path / "b",
                                              "--no-progress"], monkeypatch)
    assert not bars(quiet, "recording")


def test_every_long_command_takes_no_progress():
    from datagen.cli.main import build_parser as datagen_parser
    from diagnostics.cli import build_parser as diagnostics_parser

    for parser, argv in ((diagnostics_parser(), ["train", "D", "--method", "cnn", "--out", "R"]),
                         (diagnostics_parser(), ["evaluate", "R", "D"]),
                         (diagnostics_parser(), ["predict", "R", "D"]),
                         (diagnostics_parser(), ["demo"]),
                         (datagen_parser(), ["generate", "--out", "D"]),
                         (datagen_parser(), ["import", "table", "T", "--out", "D"]),
                         (datagen_parser(), ["import", "cwru", "F", "--out", "D"])):
        assert parser.parse_args(argv + ["--no-progress"]).no_progress
        assert not parser.parse_args(argv).no_progress


def test_planning_a_long_sweep_shows_its_runs(monkeypatch):
    from datagen.config import config_dir
    from datagen.generation import planning
    from datagen.generation.sweep import load_sweep

    sweep = load_sweep(config_dir() / "quick.toml")

    def shown(show: bool, delay_s: float) -> set[int]:
        with monkeypatch.context() as patch:
            patch.setattr(planning, "PROGRESS_DELAY_S", delay_s)
            patch.setattr(sys, "stderr", Terminal())
            planning.plan(sweep, progress=show)
            return bars(sys.stderr.getvalue(), "run")
    assert shown(True, 0.0) == {32}             # as if it took long
    assert shown(False, 0.0) == set()
    assert shown(True, 60.0) == set()           # shorter than the delay: nothing
