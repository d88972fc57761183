"""Property: every malformed label table, CSV or TOML, ends the import command in
exit code 1 or 2 with one line on stderr and no traceback, and writes nothing."""
from __future__ import annotations

import contextlib
import io
import math
from pathlib import Path
import shutil
import tempfile

from hypothesis import HealthCheck, given, settings, strategies as st
import numpy as np

from datagen.cli import main as cli
from datagen.dataset import SPLITS
from datagen.physics.faults import FAULT_TYPES, canonical_fault_type

from importdata import write_csv_table, write_toml_table

VARIABLE = "signal_main"        # the one variable of the recording the table points at
VALID = {"file": "rec.npz", "recording_id": "rec", "fault_type": "inner",
         "bearings": {"de": "6205-2RS"}, "channels": {"acc_x": VARIABLE}, "fs_hz": 12000.0,
         "speed_hz": 30.0, "split": "train", "record_samples": 500}
REQUIRED = ("file", "fault_type", "bearings", "channels")

TEXT = st.text(st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=20)


def _not_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return True
    return False


def _outside(low: float, high: float):
    """Numbers outside [low, high], non-finite ones, and text that is no number."""
    return st.one_of(st.floats(max_value=low, exclude_max=True),
                     st.floats(min_value=high, exclude_min=True),
                     st.sampled_from([math.nan, math.inf, -math.inf]),
                     TEXT.filter(lambda s: s.strip() and _not_number(s.strip())))


def _not_choice(choices, canonical=lambda s: s):
    return TEXT.filter(lambda s: s.strip() and canonical(s.strip()) not in choices)


BAD_VALUES = {
    "fs_hz": _outside(1.0, 1e8),
    "speed_hz": _outside(0.1, 2000.0),
    "record_samples": st.one_of(st.integers(max_value=15), st.integers(min_value=1001),
                                TEXT.filter(lambda s: s.strip() and _not_number(s.strip()))),
    "fault_type": _not_choice(FAULT_TYPES, canonical_fault_type),
    "split": _not_choice(SPLITS),
    "bearings": TEXT.filter(lambda s: "6205" not in s and "6203" not in s),
    "channels": TEXT.filter(lambda s: VARIABLE not in s),
    "file": TEXT.filter(lambda s: s.strip() not in ("", "rec.npz") and "/" not in s),
    "fault_width_mm": _outside(0.0, 1000.0),
}

MUTATIONS = st.one_of(
    st.tuples(st.just("value"), st.sampled_from(sorted(BAD_VALUES))).flatmap(
        lambda kv: st.tuples(st.just("value"), st.just(kv[1]), BAD_VALUES[kv[1]])),
    st.tuples(st.just("drop"), st.sampled_from(REQUIRED), st.none()),
    st.tuples(st.just("unknown"), st.from_regex(r"\A[a-z]{1,12}\Z").filter(
        lambda k: k not in VALID and k not in _all_keys()), TEXT),
    st.tuples(st.just("conflict"), st.sampled_from(["speed_rpm", "speed_profile_hz", "fs_from",
                                                    "record_s"]), st.none()),
    st.tuples(st.just("normal_with_defect"), st.just("fault_width_mm"),
              st.floats(min_value=0.001, max_value=10.0)),
)
CONFLICTS = {"speed_rpm": 1800.0, "speed_profile_hz": [(0.0, 10.0), (1.0, 20.0)],
             "fs_from": VARIABLE, "record_s": 0.01}


def _all_keys() -> set[str]:
    from datagen.importing.table import ROW
    return set(ROW)


def _mutate(kind: str, key: str, value) -> dict:
    row = dict(VALID)
    if kind == "value":
        row[key] = value
    elif kind == "drop":
        del row[key]
    elif kind == "unknown":
        row[key] = value
    elif kind == "conflict":
        row[key] = CONFLICTS[key]
    else:
        row.update(fault_type="normal", fault_width_mm=value)
    return row


def _run(folder: Path, table: Path) -> tuple[int, list[str]]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(["import", "table", str(table), "--out", str(folder / "ds")])
    return code, err.getvalue().strip().splitlines()


def _check(folder: Path, table: Path) -> None:
    """Refused in one line, and nothing left in folder: no dataset, no lock file."""
    before = sorted(folder.iterdir())
    code, err = _run(folder, table)
    assert code in (1, 2), (code, err, table.read_text(errors="replace"))
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert sorted(folder.iterdir()) == before


SETTINGS = settings(max_examples=60, deadline=None, derandomize=True,   # the same examples in CI
                    suppress_health_check=[HealthCheck.too_slow])


def _folder() -> tempfile.TemporaryDirectory:
    folder = tempfile.TemporaryDirectory()
    np.savez(Path(folder.name) / "rec.npz", **{VARIABLE: np.ones(1000)})
    return folder


def test_the_valid_table_imports():
    with _folder() as name:
        folder = Path(name)
        for write in (write_toml_table, write_csv_table):
            table = write(folder / f"labels.{'toml' if write is write_toml_table else 'csv'}",
                          [VALID])
            assert _run(folder, table) == (0, [])
            shutil.rmtree(folder / "ds")


@SETTINGS
@given(mutation=MUTATIONS, kind=st.sampled_from(["toml", "csv"]))
def test_a_malformed_row_is_one_line_and_nothing_written(mutation, kind):
    with _folder() as name:
        folder = Path(name)
        write = write_toml_table if kind == "toml" else write_csv_table
        _check(folder, write(folder / f"labels.{kind}", [_mutate(*mutation)]))


@SETTINGS
@given(text=st.one_of(st.text(st.characters(blacklist_categories=("Cs",)), max_size=200),
                      st.binary(max_size=200).map(lambda b: b.decode("latin-1"))),
       kind=st.sampled_from(["toml", "csv"]))
def test_any_text_as_a_table_is_one_line_and_nothing_written(text, kind):
    with _folder() as name:
        folder = Path(name)
        table = folder / f"labels.{kind}"
        table.write_text(text, encoding="utf-8")
        _check(folder, table)
