"""Edited shards are not read as data: a metadata value outside its vocabulary or range
(a noise_at_read shard rewritten with its sha256 fixed in the manifest, to hold a NaN
SNR, -300 dB, a noise kind ``blue``, a negative seed) is named by verify and refused
by every reader; train and evaluate check each shard's sha256 before using it; info
notes where the manifest and its shards disagree."""
from __future__ import annotations

import json
import math
from pathlib import Path
import shutil

from hypothesis import given, settings, strategies as st
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from datagen.cli import main as datagen_cli
from datagen.dataset import (DatasetError, describe, encode_shard, open_dataset, read_records,
                             sha256_file, verify, write_records)
from datagen.dataset.values import value_problems
from diagnostics.representations.windows import WindowSpec, load_windows

from test_dataset import measured_record


@pytest.fixture(scope="module")
def noise_at_read(tmp_path_factory) -> Path:
    """A dataset of the noise_at_read layout: each run's clean record with its signals,
    its noisy record without (drawn when read)."""
    records = []
    for i, split in enumerate(("train", "val", "test")):
        records.append(measured_record(f"run{i}", split, n=2000))
        noisy = measured_record(f"run{i}", split, n=2000, snr=6.0, kind="white", seed=7 + i)
        noisy.update({name: None for name in ("acc_DE", "acc_FE", "acc_BA")})
        records.append(noisy)
    root = tmp_path_factory.mktemp("nar") / "ds"
    write_records(root, records, {"source": "test"})
    manifest = json.loads((root / "manifest.json").read_text())
    manifest["layout"] = "noise_at_read"
    (root / "manifest.json").write_text(json.dumps(manifest))
    assert verify(root) == []
    return root


def _rewrite(root: Path, column: str, value, tmp_path: Path, row: int = 1) -> Path:
    """A copy of the dataset whose first shard holds ``value`` in ``column`` of a row,
    rewritten by the project's own writer and its sha256 fixed in the manifest."""
    copy = tmp_path / "edited"
    shutil.rmtree(copy, ignore_errors=True)
    shutil.copytree(root, copy)
    shard = open_dataset(copy).shard_paths[0]
    table = pq.read_table(shard)
    values = table.column(column).to_pylist()
    values[row] = value
    table = table.set_column(table.schema.get_field_index(column), table.schema.field(column),
                             pa.array(values, type=table.schema.field(column).type))
    shard.write_bytes(encode_shard(table))
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["shards"][0].update(sha256=sha256_file(shard), bytes=shard.stat().st_size)
    (copy / "manifest.json").write_text(json.dumps(manifest))
    return copy


@pytest.mark.parametrize("column, value, needle", [
    ("snr_db", math.nan, "snr_db = nan: expected +inf for a clean record, a number in [-60, "
                         "120] dB for a noisy one"),
    ("snr_db", -300.0, "snr_db = -300.0: expected"),
    ("noise_kind", "blue", "noise_kind = 'blue': expected one of none, white, pink"),
    ("noise_seed", -5, "noise_seed = -5.0: expected a number in [0, 9.22337e+18]"),
    ("fault_type", "crack", "fault_type = 'crack': expected one of normal, inner"),
    ("fs", 0.0, "fs = 0.0: expected a number in [1, 1e+08]")])
def test_a_value_out_of_range_is_named_by_verify_and_refused_by_readers(
        noise_at_read, tmp_path, capsys, column, value, needle):
    root = _rewrite(noise_at_read, column, value, tmp_path)
    problems = verify(root)
    assert any(p.startswith("records/part-00000.parquet: record 'run0-white6.0': ")
               and needle in p for p in problems), problems
    assert datagen_cli.main(["verify", str(root)]) == 1
    assert needle in capsys.readouterr().out
    for read in (lambda: read_records(root, columns=["record_id", column, "acc_DE"]),
                 lambda: np.asarray(load_windows(root, None, WindowSpec(channels=["acc_DE"],
                                                                        length=100))[0])):
        with pytest.raises(DatasetError, match="run datagen verify") as err:
            read()
        assert needle in str(err.value) and "\n" not in str(err.value)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.sampled_from(["snr_db", "noise_seed", "fs", "hp_speed_hz", "fault_width_mm",
                        "noise_kind", "split"]),
       st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-2**62, 2**62),
                 st.text(max_size=6)))
def test_any_value_is_taken_or_named(column, value):
    """Whatever a column is edited to hold, the values check either takes it or names
    the column and the record, in one line."""
    record = measured_record("run0", "train", snr=6.0, kind="white", seed=3)
    try:
        table = pa.table({"record_id": ["r"], **{name: [record[name]] for name in
                                                  ("snr_db", "noise_seed", "fs", "hp_speed_hz",
                                                   "fault_width_mm", "noise_kind", "split")}})
        table = table.set_column(table.schema.get_field_index(column), column,
                                 pa.array([value], type=table.schema.field(column).type))
    except (pa.ArrowException, OverflowError, TypeError, ValueError):
        return                  # not a value the column's type holds
    problems = value_problems(table)
    assert all(p.startswith("record 'r': ") and "\n" not in p for p in problems)
    good = {"snr_db": lambda v: -60 <= v <= 120, "noise_seed": lambda v: v >= 0,
            "fs": lambda v: 1 <= v <= 1e8, "hp_speed_hz": lambda v: 0.1 <= v <= 2000,
            "fault_width_mm": lambda v: math.isnan(v) or 0 <= v <= 1000,
            "noise_kind": lambda v: v in ("white", "pink"),
            "split": lambda v: v in ("train", "val", "test")}[column]
    assert (problems == []) == bool(good(table.column(column)[0].as_py())), problems


def test_flipped_bytes_are_refused_before_use(noise_at_read, tmp_path):
    copy = tmp_path / "flipped"
    shutil.copytree(noise_at_read, copy)
    shard = open_dataset(copy).shard_paths[0]
    raw = bytearray(shard.read_bytes())
    raw[len(raw) // 3] ^= 0x01
    shard.write_bytes(bytes(raw))
    with pytest.raises(DatasetError, match="part-00000.parquet: sha256 mismatch with manifest"):
        load_windows(copy, "train", WindowSpec(channels=["acc_DE"], length=100))


@pytest.mark.parametrize("edit, needle", [
    (lambda m: m["counts"].update(records=99), "counts.records = 99, the shards hold 6"),
    (lambda m: m.update(channels=[*m["channels"], "acc_XX"]),
     "its columns are not those of manifest.json (channels acc_DE, acc_FE, acc_BA; it lists "
     "acc_DE, acc_FE, acc_BA, acc_XX)"),
    (lambda m: m["shards"].append(dict(m["shards"][0])), "listed 2 times")])
def test_info_notes_a_manifest_its_shards_disagree_with(noise_at_read, tmp_path, edit, needle):
    copy = tmp_path / "ds"
    shutil.copytree(noise_at_read, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    edit(manifest)
    (copy / "manifest.json").write_text(json.dumps(manifest))
    notes = [line for line in describe(copy).splitlines() if line.startswith("note:")]
    assert any(needle in note for note in notes), notes


@pytest.fixture(scope="module")
def three_shards(tmp_path_factory) -> Path:
    """A stored_noise dataset of three runs, one shard each."""
    records = [measured_record(f"run{i}", split, n=2000, **noise)
               for i, split in enumerate(("train", "val", "test"))
               for noise in ({}, {"snr": 6.0, "kind": "white", "seed": 7 + i})]
    root = write_records(tmp_path_factory.mktemp("three") / "ds", records, {"source": "test"},
                         max_shard_mb=0.01)
    assert len(open_dataset(root).shard_paths) == 3 and verify(root) == []
    return root


def _shards_rewritten(root: Path, copy: Path, change, first: int) -> Path:
    """A copy whose first ``first`` shards are ``change(table)``, sha256 fixed."""
    shutil.copytree(root, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    for entry in manifest["shards"][:first]:
        path = copy / entry["path"]
        path.write_bytes(encode_shard(change(pq.read_table(path))))
        entry["sha256"], entry["bytes"] = sha256_file(path), path.stat().st_size
    (copy / "manifest.json").write_text(json.dumps(manifest))
    return copy


def _fs_as_float32(table: pa.Table) -> pa.Table:
    index = table.schema.get_field_index("fs")
    return table.set_column(index, pa.field("fs", pa.float32()),
                            table["fs"].cast(pa.float32()))


@pytest.mark.parametrize("change, first, note", [
    (lambda t: t.drop_columns(["acc_BA"]), 2,
     "records/part-00000.parquet and 1 more shard: its columns are not those of manifest.json "
     "(channels acc_DE, acc_FE; it lists acc_DE, acc_FE, acc_BA)"),
    (_fs_as_float32, 1, "records/part-00000.parquet: its columns are not those of "
                        "manifest.json (column fs of type float; it lists double)"),
    (_fs_as_float32, 3, "every shard (3): its columns are not those of manifest.json "
                        "(column fs of type float; it lists double)")])
def test_info_notes_shards_of_other_columns_once_with_what_differs(three_shards, tmp_path,
                                                                   change, first, note):
    copy = _shards_rewritten(three_shards, tmp_path / "ds", change, first)
    notes = [line for line in describe(copy).splitlines() if line.startswith("note:")]
    assert len(notes) == 1 and note in notes[0], notes
    problems = verify(copy)
    difference = note.split("manifest.json (", 1)[1]
    assert len(problems) == first and problems[0] == \
        f"records/part-00000.parquet: schema differs from the record schema ({difference}"


@pytest.mark.parametrize("edit, expected", [
    (lambda m: m["counts"].update(records=99),
     ["manifest.json: counts.records = 99, the shards hold 6"]),
    (lambda m: m.update(channels=[*m["channels"], "acc_XX"]),
     ["every shard (3): its columns are not those of manifest.json (channels acc_DE, acc_FE, "
      "acc_BA; it lists acc_DE, acc_FE, acc_BA, acc_XX)"]),
    (lambda m: m["shards"].append(dict(m["shards"][1])),
     ["manifest.json: records/part-00001.parquet listed 2 times",
      "manifest.json: counts.shards = 3, it lists 4"])])
def test_info_says_each_disagreement_once_and_counts_each_shard_once(three_shards, tmp_path,
                                                                    edit, expected):
    """A manifest edited: each problem one note (not one per shard, not twice in two
    wordings), and the counts those of the shards, a shard listed twice counted once."""
    copy = tmp_path / "ds"
    shutil.copytree(three_shards, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    edit(manifest)
    (copy / "manifest.json").write_text(json.dumps(manifest))
    lines = describe(copy).splitlines()
    assert [line for line in lines if line.startswith("note:")] == [
        f"note: {problem}; run datagen verify" for problem in expected]
    assert lines[1].startswith("3 runs, 6 records, 3 shards, ")


@pytest.mark.slow
def test_evaluate_refuses_a_shard_with_flipped_bytes(trained, quick, tmp_path, capsys):
    from diagnostics.cli import main
    copy = tmp_path / "quick"
    shutil.copytree(quick, copy)
    for shard in open_dataset(copy).shard_paths:
        raw = bytearray(shard.read_bytes())
        raw[len(raw) // 3] ^= 0x01
        shard.write_bytes(bytes(raw))
    assert main(["evaluate", str(trained / "features-linear"), str(copy), "--out",
                 str(tmp_path / "e")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sha256 mismatch with manifest.json" in err[0], err
    assert not (tmp_path / "e").exists()
