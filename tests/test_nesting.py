"""JSON files nested past Python's recursion limit, or too large, or not regular
files: each refused in one line from its size and nesting, before it is parsed."""
from __future__ import annotations

import json
import os

from hypothesis import given, settings, strategies as st
import pytest

from datagen.cli import main as datagen_cli
from datagen.reading import MAX_JSON_DEPTH, json_depth, read_json
from diagnostics import cli as diagnostics_cli
from diagnostics.models.wdcnn import CheckpointError, load_checkpoint

DEEP = "[" * 100_000 + "]" * 100_000
JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False),
              st.text(alphabet='ab"\\[]{}\n', max_size=8)),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.text(alphabet='k"\\[{', max_size=4), inner,
                                            max_size=3)), max_leaves=20)


def _depth(value) -> int:
    if isinstance(value, list):
        return 1 + max(map(_depth, value), default=0)
    if isinstance(value, dict):
        return 1 + max(map(_depth, value.values()), default=0)
    return 0


@settings(max_examples=200, deadline=None, derandomize=True)
@given(JSON_VALUES)
def test_the_depth_is_measured_without_parsing(value):
    """Brackets and escaped quotes inside strings do not count."""
    assert json_depth(json.dumps(value).encode()) == _depth(value)


def test_a_deep_or_large_or_special_file_is_refused(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text(DEEP)
    with pytest.raises(ValueError, match=f"nested 100000 levels deep, more than the "
                                         f"{MAX_JSON_DEPTH}"):
        read_json(deep)
    with pytest.raises(ValueError, match="above the limit of 10"):
        read_json(deep, max_bytes=10)
    os.mkfifo(tmp_path / "fifo.json")
    with pytest.raises(ValueError, match="not a regular file"):
        read_json(tmp_path / "fifo.json")


def _one_line(code: int, err: str, needle: str) -> None:
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and needle in lines[0], err


def test_a_deep_manifest_is_one_line(tmp_path, capsys):
    (tmp_path / "ds").mkdir()
    (tmp_path / "ds" / "manifest.json").write_text(DEEP)
    for command in ("info", "verify"):
        code = datagen_cli.main([command, str(tmp_path / "ds")])
        _one_line(code, capsys.readouterr().err, "manifest.json: cannot read the manifest "
                                                 "(nested 100000 levels deep")


def test_a_deep_run_file_is_one_line(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "method.json").write_text(DEEP)
    code = diagnostics_cli.main(["evaluate", str(run), str(tmp_path)])
    _one_line(code, capsys.readouterr().err, "method.json: unreadable (nested 100000 levels")
    (run / "model.json").write_text(DEEP)
    (run / "model.pt").write_bytes(b"")
    with pytest.raises(CheckpointError, match="model.json: not valid JSON .nested 100000"):
        load_checkpoint(run)


def test_deep_metrics_are_one_line(tmp_path, capsys):
    (tmp_path / "metrics.json").write_text(DEEP)
    code = diagnostics_cli.main(["report", str(tmp_path / "metrics.json"), "--out",
                                 str(tmp_path / "r.html")])
    _one_line(code, capsys.readouterr().err, "metrics.json: unreadable (nested 100000")
    assert not (tmp_path / "r.html").exists()
