"""The noise_at_read layout: each run's clean record stored once, its noisy records
drawn again by the reader, bit for bit the samples of the stored_noise layout."""
import json
import pickle

import numpy as np
import pytest

from datagen.config import ConfigError
from datagen.dataset import DatasetError, describe, open_dataset, verify
from datagen.generation.generator import GenerationError, generate
from datagen.generation.sweep import load_sweep, sweep_size
from diagnostics.representations.windows import WindowArray, WindowSpec

pytestmark = pytest.mark.slow   # generates two small sweeps

SWEEP = """
seed = 5
[base]
simulation.duration_s = 0.12
simulation.settle_s = 0.02
simulation.fs_hz = 12800.0
[sweep.random]
"fault.phase_deg" = { uniform = [0.0, 360.0] }
[[sweep.group]]
name = "normal"
realizations = 2
grid = { "fault.type" = "normal" }
[[sweep.group]]
name = "inner"
grid = { "fault.type" = "inner", "fault.width_mm" = [0.5, 1.0] }
[noise]
kinds = ["white", "pink"]
snr_db = [6.0, -6.0]
[split]
train = 0.5
val = 0.25
test = 0.25
[output]
max_shard_mb = 0.3
"""
LEVELS = 5      # clean, and two kinds at two levels


@pytest.fixture(scope="module")
def layouts(tmp_path_factory):
    """The same sweep generated in both layouts: {layout: dataset root}."""
    folder = tmp_path_factory.mktemp("layouts")
    config = folder / "sweep.toml"
    config.write_text(SWEEP)
    roots = {}
    for layout in ("stored_noise", "noise_at_read"):
        roots[layout] = folder / layout
        generate(config, roots[layout], workers=1, progress=False, layout=layout)
    return roots


def _signals(root, **read):
    data = open_dataset(root)
    frame = data.read(columns=["record_id", *read.pop("channels", data.channels)], **read)
    return frame.set_index("record_id")


def test_every_record_reads_bit_identical_in_both_layouts(layouts):
    stored, drawn = (_signals(layouts[k]) for k in ("stored_noise", "noise_at_read"))
    assert list(stored.index) == list(drawn.index) and len(stored) == 4 * LEVELS
    for record_id in stored.index:
        for channel in stored.columns:
            assert stored.loc[record_id, channel].dtype == np.float32
            assert stored.loc[record_id, channel].tobytes() == \
                drawn.loc[record_id, channel].tobytes(), (record_id, channel)


def test_a_read_without_the_clean_records_and_of_one_late_channel_is_identical(layouts):
    """The clean record is filtered out and only the last channel asked for: the
    reader still finds the clean signal and draws the channels before it."""
    read = dict(channels=["acc_c_y"], filters={"noise_kind": "pink"}, split="train")
    stored, drawn = (_signals(layouts[k], **read) for k in ("stored_noise", "noise_at_read"))
    assert len(stored) > 0 and list(stored.index) == list(drawn.index)
    assert all(np.array_equal(stored.loc[r, "acc_c_y"], drawn.loc[r, "acc_c_y"])
               for r in stored.index)
    batches = list(open_dataset(layouts["noise_at_read"]).batches(
        columns=["acc_bR1_x"], filters={"noise_kind": "white"}, batch_size=3))
    assert all(b.schema.names == ["acc_bR1_x"] and b.column(0).null_count == 0 for b in batches)


def test_windows_and_pickled_readers_are_identical(layouts):
    """The windows the methods read (row group by row group), also from a reader sent
    to another process (pickled, without its caches)."""
    windows = {}
    for layout, root in layouts.items():
        data = open_dataset(root)
        if layout == "noise_at_read":
            data = pickle.loads(pickle.dumps(data))
        spec = WindowSpec(length=512, channels=("acc_bR1_y", "acc_c_x")).for_dataset(data)
        windows[layout] = np.asarray(WindowArray(data, "test", spec))
    assert windows["stored_noise"].shape[0] > 0
    assert windows["stored_noise"].tobytes() == windows["noise_at_read"].tobytes()


def test_both_layouts_hold_the_same_shards_and_row_groups(layouts):
    """So that every reader, the CNN's shuffle of shards among them, sees the records
    in the same order in either layout."""
    import pyarrow.parquet as pq
    groups = {k: [[pq.ParquetFile(p).metadata.row_group(g).num_rows
                   for g in range(pq.ParquetFile(p).num_row_groups)]
                  for p in open_dataset(root).shard_paths] for k, root in layouts.items()}
    assert len(groups["stored_noise"]) > 1
    assert groups["stored_noise"] == groups["noise_at_read"]


def test_noise_at_read_takes_about_one_level_of_the_disk(layouts):
    size = {k: sum(p.stat().st_size for p in (root / "records").glob("*.parquet"))
            for k, root in layouts.items()}
    # Tiny shards here: each file's footer (schema, statistics) weighs; on the
    # default sweep's shards the ratio is 8.8 of 9 (benchmarks/bench_layout.py).
    assert size["stored_noise"] / size["noise_at_read"] > 0.6 * LEVELS
    sweep = load_sweep(layouts["noise_at_read"].parent / "sweep.toml", layout="noise_at_read")
    assert sweep_size(sweep).bytes * LEVELS == sweep_size(load_sweep(
        layouts["noise_at_read"].parent / "sweep.toml")).bytes


def test_verify_and_info_know_the_layout(layouts):
    root = layouts["noise_at_read"]
    assert verify(root) == []
    assert "layout noise_at_read" in describe(root)
    assert "layout stored_noise" in describe(layouts["stored_noise"])


def test_verify_finds_a_noisy_record_that_lost_its_run_s_clean_signal(layouts, tmp_path):
    """A shard written with the clean signal null (the manifest rewritten to match):
    verify names the run, and a read of its noisy records says what is wrong."""
    import shutil
    import pyarrow as pa
    import pyarrow.parquet as pq
    from datagen.dataset import encode_shard, sha256_file
    root = tmp_path / "damaged"
    shutil.copytree(layouts["noise_at_read"], root)
    manifest = json.loads((root / "manifest.json").read_text())
    entry = manifest["shards"][0]
    table = pq.read_table(root / entry["path"])
    clean = np.array(table["noise_kind"].to_pylist()) == "none"
    column = table.schema.get_field_index("acc_bR1_x")
    values = [None if c else v for c, v in zip(clean, table["acc_bR1_x"].to_pylist())]
    table = table.set_column(column, table.schema.field(column),
                             pa.array(values, type=table.schema.field(column).type))
    (root / entry["path"]).write_bytes(encode_shard(table))
    entry["sha256"], entry["bytes"] = sha256_file(root / entry["path"]), (
        root / entry["path"]).stat().st_size
    (root / "manifest.json").write_text(json.dumps(manifest))
    problems = verify(root)
    assert len(problems) == 1 and "a clean record without its signals" in problems[0]
    with pytest.raises(DatasetError, match="clean record without its acc_bR1_x signal"):
        open_dataset(root).read(columns=["acc_bR1_x"], filters={"noise_kind": "white"})


def _edited_manifest(source, root, edit):
    import shutil
    shutil.copytree(source, root)
    manifest = json.loads((root / "manifest.json").read_text())
    edit(manifest)
    (root / "manifest.json").write_text(json.dumps(manifest))
    return root


def _set_layout(layout):
    def edit(manifest):
        manifest["layout"] = manifest["config"]["output"]["layout"] = layout
    return edit


@pytest.mark.parametrize("source, edit, expected", [
    ("noise_at_read", _set_layout("stored_noise"),
     "layout = stored_noise, but the shards hold layout noise_at_read"),
    ("stored_noise", _set_layout("noise_at_read"),
     "layout = noise_at_read, but the shards hold layout stored_noise"),
    ("noise_at_read", lambda m: m.update(layout="stored_noise"),
     "layout = stored_noise, its config's output.layout = noise_at_read (the shards hold "
     "layout noise_at_read)"),
    ("noise_at_read", lambda m: m.pop("layout"),
     "no layout (expected one of stored_noise, noise_at_read) (the shards hold layout "
     "noise_at_read)"),
    ("stored_noise", lambda m: m.pop("layout"),
     "no layout (expected one of stored_noise, noise_at_read) (the shards hold layout "
     "stored_noise)")])
def test_verify_finds_a_manifest_layout_edited_or_deleted(layouts, tmp_path, capsys, source,
                                                          edit, expected):
    """The manifest is not hashed: its layout is checked against its config and against
    how the shards hold the noisy records' signals, and verify exits 1 on one line."""
    from datagen.cli.main import main
    root = _edited_manifest(layouts[source], tmp_path / "edited", edit)
    assert verify(root) == [f"manifest.json: {expected}"]
    capsys.readouterr()
    assert main(["verify", str(root)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"verification failed: manifest.json: {expected}" in err


def test_a_resume_with_the_config_and_no_layout_keeps_the_stored_layout(layouts):
    config = layouts["noise_at_read"].parent / "sweep.toml"
    manifest = generate(config, layouts["noise_at_read"], resume=True, progress=False)
    assert manifest["layout"] == "noise_at_read"


def test_bad_layouts_are_one_line_errors(tmp_path, layouts):
    config = layouts["noise_at_read"].parent / "sweep.toml"
    with pytest.raises(ConfigError, match=r"output.layout = 'sideways': expected one of "
                                          "stored_noise, noise_at_read"):
        load_sweep(config, layout="sideways")
    no_clean = tmp_path / "no_clean.toml"
    no_clean.write_text(SWEEP.replace("[noise]", "[noise]\nclean = false"))
    with pytest.raises(ConfigError, match="needs noise.clean = true"):
        load_sweep(no_clean, layout="noise_at_read")
    with pytest.raises(GenerationError, match="in layout noise_at_read, not stored_noise"):
        generate(None, layouts["noise_at_read"], resume=True, layout="stored_noise",
                 progress=False)
    damaged = tmp_path / "manifest"
    damaged.mkdir()
    manifest = json.loads((layouts["noise_at_read"] / "manifest.json").read_text())
    (damaged / "manifest.json").write_text(json.dumps({**manifest, "layout": "sideways"}))
    with pytest.raises(DatasetError, match="layout = sideways: expected one of"):
        open_dataset(damaged)
