"""A command whose stdout reader has gone (``datagen info DIR | head -2``) stops
without a word, exit 141, as a Unix tool killed by SIGPIPE: every command of both
command lines (the shared runner), the help quiet too."""
from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

import pytest

from datagen.dataset import write_records
from tinydata import ramp_rows

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    return write_records(tmp_path_factory.mktemp("pipes") / "ds",
                         ramp_rows(4, 64, splits=("train", "val", "test")), {})


def _into_closed_pipe(args: list[str]) -> subprocess.CompletedProcess:
    """Run ``python -m MODULE ARGS`` with stdout a pipe whose reader is closed."""
    read, write = os.pipe()
    os.close(read)
    try:
        return subprocess.run([sys.executable, *args], stdout=write, stderr=subprocess.PIPE,
                              text=True, cwd=REPO, timeout=120,
                              env={**os.environ, "PYTHONPATH": str(REPO)})
    finally:
        os.close(write)


@pytest.mark.parametrize("args, code", [
    (["-m", "datagen.cli", "info", "{ds}"], 141),
    (["-m", "datagen.cli", "verify", "{ds}"], 141),
    (["-m", "datagen.cli", "--help"], 0),                   # argparse's own: quiet too
    (["-m", "diagnostics.cli", "train", "--help"], 0)])
def test_a_reader_gone_ends_the_command_quietly(dataset, args, code):
    done = _into_closed_pipe([a.format(ds=dataset) for a in args])
    assert done.returncode == code and "Broken pipe" not in done.stderr
    assert done.stderr.count("\n") == (code == 1)


def test_a_failure_still_says_what_failed_with_stdout_gone(tmp_path):
    done = _into_closed_pipe(["-m", "datagen.cli", "info", str(tmp_path / "none")])
    assert done.returncode == 1 and done.stderr.count("\n") == 1
    assert "no such folder" in done.stderr
