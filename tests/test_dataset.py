"""The dataset layout: writer, readers (pandas, pyarrow.dataset), verify, info."""
import argparse
import json
import math

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as ds
import pytest

from datagen.cli import dataset as cli_dataset, main as cli
from datagen.physics.bearings import MachineBearing
from datagen.dataset import (METADATA_NAMES, PER_SAMPLE_COLUMNS, DatasetError, channel_names,
                             check_output_dir, describe, open_dataset, read_records, read_runs,
                             record_schema, records_table, verify, write_records)


def measured_record(run, split, fault="inner", fs=12000.0, n=600, snr=math.inf, kind="none",
                    seed=0):
    """A record as a measured-data importer would give it (CWRU-like channels)."""
    rng = np.random.default_rng(abs(hash((run, snr))) % 2 ** 32)
    record = {name: 0.0 for name in METADATA_NAMES}
    record.update(record_id=f"{run}-{kind}{snr}", run_id=run, split=split, machine_id="rig",
                  load="0 hp", tacho_hz=None, fault_type=fault,
                  fault_location="drive_end", bearing_model="6205-2RS", fs=fs, n_samples=n,
                  snr_db=snr, noise_kind=kind, noise_seed=seed, hp_speed_hz=29.9,
                  fault_width_mm=0.1778 if fault != "normal" else 0.0,
                  machine_bearings=[MachineBearing("drive_end", "6205-2RS", 9, 7.94, 39.04, 0.0,
                                                   1.0, 0.0, 5.4152, 3.5848, 4.7135, 0.39828)])
    record.update({ch: rng.standard_normal(n) for ch in ("acc_DE", "acc_FE", "acc_BA")})
    return record


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    records = []
    for i, (split, fault) in enumerate([("train", "inner"), ("train", "normal"),
                                        ("val", "outer"), ("test", "rolling_element")]):
        records.append(measured_record(f"run{i}", split, fault, n=600 + 100 * i))
        records.append(measured_record(f"run{i}", split, fault, n=600 + 100 * i, snr=0.0,
                                       kind="white", seed=99 + i))
    root = tmp_path_factory.mktemp("measured") / "ds"
    write_records(root, records, {"source": "test importer"}, max_shard_mb=0.03)
    return root, records


def test_write_records_gives_the_layout_with_a_manifest(measured):
    root, records = measured
    manifest = json.loads((root / "manifest.json").read_text())
    assert manifest["schema_version"] == 3 and manifest["config"] == {"source": "test importer"}
    assert manifest["counts"]["records"] == 8 and manifest["counts"]["runs"] == 4
    assert manifest["counts"]["shards"] == len(manifest["shards"]) > 1
    assert sum(s["rows"] for s in manifest["shards"]) == 8
    assert all((root / s["path"]).is_file() for s in manifest["shards"])
    assert manifest["channels"] == ["acc_DE", "acc_FE", "acc_BA"]
    assert channel_names(root) == ["acc_DE", "acc_FE", "acc_BA"]
    assert len(read_runs(root)) == 4 and read_runs(root)["run_id"].is_unique


def test_read_records_gives_metadata_and_signals_back(measured):
    root, records = measured
    meta = read_records(root)      # one value a record: not the per-sample tachometer
    assert list(meta.columns) == [n for n in METADATA_NAMES if n not in PER_SAMPLE_COLUMNS]
    assert sorted(meta["record_id"]) == sorted(r["record_id"] for r in records)
    train = read_records(root, split="train", columns=["record_id", "acc_DE", "n_samples"])
    assert set(train["record_id"]) == {r["record_id"] for r in records if r["split"] == "train"}
    by_id = {r["record_id"]: r for r in records}
    for _, row in train.iterrows():
        assert row["acc_DE"].dtype == np.float32 and len(row["acc_DE"]) == row["n_samples"]
        np.testing.assert_allclose(row["acc_DE"], by_id[row["record_id"]]["acc_DE"], rtol=1e-6)
    clean = read_records(root, filters={"noise_kind": "none", "fault_type": ["inner", "outer"]})
    assert set(clean["run_id"]) == {"run0", "run2"} and (clean["snr_db"] == math.inf).all()
    noisy = read_records(root, filters=pc.field("snr_db") < 1.0)
    assert len(noisy) == 4


def test_plain_pandas_and_pyarrow_dataset_read_the_shards(measured):
    root, _ = measured
    data = open_dataset(root)
    one = pd.read_parquet(data.shard_paths[0])
    assert "acc_BA" in one.columns and one["acc_BA"].iloc[0].dtype == np.float32
    table = ds.dataset(str(root / "records"), format="parquet").to_table()
    assert table.num_rows == 8
    field = table.schema.field("acc_DE")
    assert field.metadata == {b"unit": b"m/s^2"}
    assert pa.types.is_list(field.type) and field.type.value_type == pa.float32()
    batches = list(data.batches(columns=["record_id", "acc_FE"], batch_size=3))
    assert all(b.num_rows <= 3 for b in batches) and sum(b.num_rows for b in batches) == 8


def test_records_table_checks_columns_and_lengths():
    good = measured_record("r", "train")
    records_table([good], ["acc_DE", "acc_FE", "acc_BA"])
    missing = dict(good)
    del missing["bpfi_hz"]
    with pytest.raises(DatasetError, match="missing 'bpfi_hz'"):
        records_table([missing], ["acc_DE", "acc_FE", "acc_BA"])
    extra = dict(good, load_hp=1)
    with pytest.raises(DatasetError, match="unknown column 'load_hp'"):
        records_table([extra], ["acc_DE", "acc_FE", "acc_BA"])
    short = dict(good, acc_DE=np.zeros(5))
    with pytest.raises(DatasetError, match="acc_DE has 5 samples"):
        records_table([short], ["acc_DE", "acc_FE", "acc_BA"])
    with pytest.raises(DatasetError, match="starts with 'acc_'"):
        record_schema(["DE"])


def test_write_records_refuses_split_leaks_duplicates_and_a_used_directory(tmp_path):
    leak = [measured_record("r", "train"), measured_record("r", "test", snr=0.0, kind="white")]
    with pytest.raises(DatasetError, match="in two splits"):
        write_records(tmp_path / "a", leak, {})
    twice = [measured_record("r", "train"), measured_record("r", "train")]
    with pytest.raises(DatasetError, match="appears twice"):
        write_records(tmp_path / "b", twice, {})
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    used = tmp_path / "used"
    used.mkdir()
    (used / "notes.txt").write_text("keep me")
    with pytest.raises(DatasetError, match="not empty"):
        write_records(used, [measured_record("r", "train")], {})
    with pytest.raises(DatasetError, match="not a dataset; refusing"):
        check_output_dir(used, overwrite=True)
    assert (used / "notes.txt").read_text() == "keep me"


def _run_cli(argv):
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    cli_dataset.add_commands(sub)
    args = parser.parse_args(argv)
    args.func(args)


def test_verify_names_a_corrupt_truncated_or_missing_shard(measured, tmp_path, capsys):
    import shutil

    root = tmp_path / "copy"
    shutil.copytree(measured[0], root)
    assert verify(root) == []
    _run_cli(["verify", str(root)])
    assert "ok" in capsys.readouterr().out
    shards = open_dataset(root).shard_paths
    raw = bytearray(shards[0].read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    shards[0].write_bytes(bytes(raw))
    shards[1].write_bytes(shards[1].read_bytes()[:100])
    shards[2].rename(shards[2].with_name("part-00099.parquet"))
    problems = verify(root)
    assert len(problems) == 4
    assert problems[0].startswith("records/part-00000.parquet: sha256 mismatch")
    assert problems[1].startswith("records/part-00001.parquet: sha256 mismatch")
    assert problems[2] == "records/part-00002.parquet: missing"
    assert problems[3].startswith("records/part-00099.parquet: not in manifest.json")
    assert cli.main(["verify", str(root)]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "part-00000.parquet" in err and "3 more" in err
    # info reads the records: a damaged shard is one line, not a traceback
    assert cli.main(["info", str(root)]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "cannot read the records" in err


def test_a_damaged_page_is_an_error_on_read_not_changed_samples(measured, tmp_path):
    import shutil

    import pyarrow.parquet as pq

    from diagnostics.representations.windows import WindowSpec, load_windows

    root = tmp_path / "copy"
    shutil.copytree(measured[0], root)
    shard = open_dataset(root).shard_paths[0]
    group = pq.read_metadata(shard).row_group(0)
    chunk = next(group.column(i) for i in range(group.num_columns)
                 if group.column(i).path_in_schema.startswith("acc_DE."))
    raw = bytearray(shard.read_bytes())
    raw[chunk.data_page_offset + chunk.total_compressed_size // 2] ^= 0x10
    shard.write_bytes(bytes(raw))
    with pytest.raises(DatasetError, match="CRC checksum verification failed"):
        read_records(root, columns=["acc_DE"])
    # Windows are cut for train and evaluate, which check the shards' bytes first.
    with pytest.raises(DatasetError, match="part-00000.parquet: sha256 mismatch with manifest"):
        np.asarray(load_windows(root, None, WindowSpec(channels=["acc_DE"], length=100))[0])


def test_open_dataset_errors_are_one_line(tmp_path):
    with pytest.raises(DatasetError, match="nothing: no such folder"):
        open_dataset(tmp_path / "nothing")
    with pytest.raises(DatasetError, match="no manifest.json"):
        open_dataset(tmp_path)
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(DatasetError, match="cannot read the manifest"):
        open_dataset(tmp_path)
    (tmp_path / "manifest.json").write_text('{"schema_version": 99}')
    with pytest.raises(DatasetError, match="schema_version = 99"):
        open_dataset(tmp_path)


@pytest.mark.parametrize("edit, needle", [
    (lambda m: m.pop("channels"), "channels = None: expected a list"),
    (lambda m: m.update(shards=None), "shards = None: expected a list"),
    (lambda m: m.update(shards=[]), "shards = []: expected at least one shard"),
    (lambda m: m["shards"][1].pop("path"), "shards[1].path = None: expected a string"),
    (lambda m: m["shards"][0].update(rows="x"), "shards[0].rows = x: expected an integer"),
    (lambda m: m["shards"][0].update(path="../../elsewhere.parquet"),
     "a path inside the dataset folder"),
    (lambda m: m.update(counts="x"), "counts = x: expected a table"),
    (lambda m: m.pop("runs"), "runs = None: expected a table"),
    (lambda m: m["counts"].pop("records"), "counts.records = None: expected an integer"),
    (lambda m: m.pop("source"), "source = None: expected a string"),
])
def test_a_damaged_manifest_is_named_in_one_line(measured, tmp_path, capsys, edit, needle):
    import shutil

    root = tmp_path / "copy"
    shutil.copytree(measured[0], root)
    manifest = json.loads((root / "manifest.json").read_text())
    edit(manifest)
    (root / "manifest.json").write_text(json.dumps(manifest))
    for command in ("info", "verify"):
        assert cli.main([command, str(root)]) == 1
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and needle in err and "a damaged manifest" in err


def test_describe_counts_the_records(measured):
    text = describe(measured[0])
    assert "4 runs, 8 records" in text
    assert "  inner: 2" in text and "  rolling_element: 2" in text
    assert "  drive_end: 8" in text and "  train: 4" in text and "  29.9 Hz: 8" in text
    assert "acc_DE: list<element: float> [m/s^2]" in text


def test_describe_bins_many_speeds(tmp_path):
    records = []
    for i in range(14):
        record = measured_record(f"run{i}", "train", n=64)
        record["hp_speed_hz"] = 20.0 + 2 * i
        records.append(record)
    write_records(tmp_path / "speeds", records, {})
    text = describe(tmp_path / "speeds")
    assert "  [20, 30) Hz: 5\n  [30, 40) Hz: 5\n  [40, 50) Hz: 4" in text


def test_info_summarizes_many_severities_lists_them_with_all_and_draws_them(tmp_path,
                                                                           capsys):
    """A population's sizes, each drawn per run: one line per class by default (its
    records, sizes and ranges), every size with --all, their histograms with --figure."""
    records = [measured_record("healthy", "train", fault="normal", n=64)]
    for i in range(30):
        record = measured_record(f"run{i}", "train", fault=("inner", "outer")[i % 2], n=64)
        record.update(fault_width_mm=0.02 * 1.2 ** i, fault_depth_mm=0.1 + 0.01 * i)
        records.append(record)
    root = write_records(tmp_path / "many", records, {})
    lines = describe(root).splitlines()
    start = lines.index("faulted records per severity (width x depth): 30 values (datagen "
                        "info --all lists each):")
    assert lines[start + 1:start + 4] == [
        "  inner: 15 records of 15 sizes, width 0.02-3.3 mm, depth 0.1-0.38 mm",
        "  outer: 15 records of 15 sizes, width 0.024-3.96 mm, depth 0.11-0.39 mm",
        "records per HP speed:"]
    listed = describe(root, everything=True).splitlines()
    start = listed.index("faulted records per severity (width x depth):")
    assert len(listed) == len(lines) + 28 and listed[start + 1] == "  inner 0.02 x 0.1 mm: 1"
    figure = tmp_path / "sizes.png"
    assert cli.main(["info", str(root), "--all", "--figure", str(figure)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "  outer 3.95627 x 0.39 mm: 1" in out
    assert "faulted runs per class, fault width; depth (mm, min / p10 / median / p90 / max):" \
        in out and any(line.startswith("  inner (15 runs): 0.02 / ") for line in out)
    assert figure.stat().st_size > 10_000


def test_a_long_section_shows_its_first_values_and_a_count(tmp_path):
    records = [measured_record(f"run{i}", "train", n=64) for i in range(14)]
    for i, record in enumerate(records):
        record["fault_location"] = f"position_{i:02d}"
    root = write_records(tmp_path / "places", records, {})
    lines = describe(root).splitlines()
    start = lines.index("records per location: 14 values (datagen info --all lists each):")
    assert lines[start + 1:start + 14] == [f"  position_{i:02d}: 1" for i in range(12)] + [
        "  ... and 2 more"]


def _edited(measured, tmp_path, edit) -> "Path":
    import shutil
    root = tmp_path / "edited"
    shutil.copytree(measured[0], root)
    manifest = json.loads((root / "manifest.json").read_text())
    edit(manifest)
    (root / "manifest.json").write_text(json.dumps(manifest))
    return root


@pytest.mark.parametrize("edit, needle", [
    (lambda m: m["shards"].append(dict(m["shards"][0])), "listed 2 times"),
    (lambda m: m["shards"].pop(), "not in manifest.json"),
    (lambda m: m["counts"].update(records=m["counts"]["records"] + 1), "counts.records ="),
    (lambda m: m["counts"]["split"].update(train=99), "counts.split ="),
])
def test_readers_refuse_and_verify_reports_a_manifest_that_disagrees_with_its_shards(
        measured, tmp_path, edit, needle):
    """A shard listed twice counted its records twice, a shard left out of the manifest
    gave fewer windows, edited counts passed verify: every reader of windows refuses
    such a dataset, verify names the problem and info notes it."""
    from diagnostics.representations.windows import WindowSpec, load_windows
    root = _edited(measured, tmp_path, edit)
    assert any(needle in problem for problem in verify(root))
    with pytest.raises(DatasetError, match="its manifest and its shards disagree"):
        load_windows(root, "train", WindowSpec(channels=["acc_DE"], length=100))
    assert "note:" in describe(root)
