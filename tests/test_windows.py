"""Reading windows from record shards: record boundaries, splits, channels, resampling,
normalization, and the streaming dataset against the in-memory reader.

The helpers at the top write tiny datasets with the record schema's columns; the
other diagnostics tests import them.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
from torch.utils.data import DataLoader

from datagen import simulate
from diagnostics.windows import (CLASSES, DatasetError, WindowDataset, WindowSpec, encode_labels,
                                 load_windows, order_rate, record_table, record_windows,
                                 resample, resampled_length, window_blocks, window_rate)

FAULT_NAMES = {"none": "normal", "inner": "inner", "outer": "outer", "ball": "rolling_element"}
STRING_COLUMNS = ("record_id", "run_id", "split", "fault_type", "fault_location", "bearing_model",
                  "machine_bearings", "noise_kind")
INT_COLUMNS = ("n_samples", "noise_seed")
FLOAT_COLUMNS = ("fs", "hp_speed_hz", "lp_speed_hz", "hp_speed_rpm", "lp_speed_rpm", "speed_ratio",
                 "order_reference_hz", "fault_width_mm", "fault_depth_mm", "fault_phase_deg",
                 "bpfi_hz", "bpfo_hz", "bsf_hz", "ftf_hz", "fvc_hz", "bpfi_order", "bpfo_order",
                 "bsf_order", "ftf_order", "fvc_order", "snr_db")
SIM_CHANNELS = ("acc_bR1_x", "acc_bR1_y", "acc_bL1_x", "acc_bL1_y", "acc_c_x", "acc_c_y")


JIS6306_ORDERS = {"bpfi": 4.9154, "bpfo": 3.0846, "bsf": 2.0705, "ftf": 0.3856, "fvc": 3.0846}


def machine_json(shaft_hz: float, bpfi_hz: float, bpfo_hz: float, bsf_hz: float,
                 ftf_hz: float) -> str:
    """machine_bearings of a machine with one bearing of these lines (Hz)."""
    return json.dumps([{"position": "support_right", "bearing_model": "JIS6306",
                        "shaft_hz": shaft_hz, "bpfi_hz": bpfi_hz, "bpfo_hz": bpfo_hz,
                        "bsf_hz": bsf_hz, "ftf_hz": ftf_hz}])


def one_bearing_machine(shaft_hz: float) -> str:
    """machine_bearings of a machine with one JIS6306, its inner ring at shaft_hz."""
    return machine_json(shaft_hz, *(JIS6306_ORDERS[name] * shaft_hz
                                    for name in ("bpfi", "bpfo", "bsf", "ftf")))


def synthetic_row(record_id: str, split: str, fault_type: str, channels: dict[str, np.ndarray],
                  fs: float = 25600.0, shaft_hz: float = 30.0, **fields) -> dict:
    """One record with every contract column; bearing orders of the JIS6306 at 0 contact angle."""
    n = len(next(iter(channels.values())))
    orders = JIS6306_ORDERS
    row = {"record_id": record_id, "run_id": record_id.split("/")[0], "split": split,
           "fault_type": fault_type, "fault_location": "support_right", "bearing_model": "JIS6306",
           "fs": fs, "n_samples": n, "hp_speed_hz": shaft_hz, "lp_speed_hz": shaft_hz / 1.5,
           "hp_speed_rpm": 60 * shaft_hz, "lp_speed_rpm": 40 * shaft_hz, "speed_ratio": 1.5,
           "order_reference_hz": shaft_hz, "machine_bearings": one_bearing_machine(shaft_hz),
           "fault_width_mm": 0.0 if fault_type == "normal" else 0.3,
           "fault_depth_mm": 0.0 if fault_type == "normal" else 2.5, "fault_phase_deg": 0.0,
           "snr_db": math.inf, "noise_kind": "none", "noise_seed": 0}
    for name, order in orders.items():
        row[f"{name}_order"] = order
        row[f"{name}_hz"] = order * shaft_hz
    row.update(fields)
    row.update(channels)
    return row


def simulated_row(record_id: str, split: str, fault: str = "inner", hp_speed_hz: float = 30.0,
                  duration_s: float = 0.2, snr_db: float = math.inf, seed: int = 0) -> dict:
    """One record from a short simulation, white noise added at snr_db (inf: clean)."""
    result = simulate(overrides={"fault.type": fault, "operating.hp_speed_hz": hp_speed_hz,
                                 "simulation.duration_s": duration_s})
    rng = np.random.default_rng(seed)
    channels = {}
    for name, x in result.channels.items():
        if math.isfinite(snr_db):
            x = x + rng.standard_normal(x.size) * math.sqrt(np.mean(x ** 2) / 10 ** (snr_db / 10))
        channels[name] = x
    meta = {k: v for k, v in result.metadata.items() if k != "fault_type"}
    return {**meta, "record_id": record_id, "run_id": record_id.split("/")[0], "split": split,
            "fault_type": FAULT_NAMES[fault], "snr_db": snr_db,
            "noise_kind": "white" if math.isfinite(snr_db) else "none", "noise_seed": seed,
            **channels}


def write_records(root: Path, rows: list[dict], rows_per_group: int | None = None,
                  n_shards: int = 1) -> Path:
    """Write rows as <root>/records/part-NNNNN.parquet shards; returns root."""
    folder = Path(root) / "records"
    folder.mkdir(parents=True, exist_ok=True)
    channels = [k for k in rows[0] if k.startswith("acc_")]
    fields = ([pa.field(c, pa.string()) for c in STRING_COLUMNS]
              + [pa.field(c, pa.int64()) for c in INT_COLUMNS]
              + [pa.field(c, pa.float64()) for c in FLOAT_COLUMNS]
              + [pa.field(c, pa.list_(pa.float32()), metadata={"unit": "m/s^2"}) for c in channels])
    schema = pa.schema(fields)
    per_shard = math.ceil(len(rows) / n_shards)
    for shard in range(n_shards):
        part = rows[shard * per_shard:(shard + 1) * per_shard]
        columns = {f.name: [r[f.name] if not f.name.startswith("acc_")
                            else np.asarray(r[f.name], dtype=np.float32) for r in part]
                   for f in fields}
        table = pa.table(columns, schema=schema)
        pq.write_table(table, folder / f"part-{shard:05d}.parquet", row_group_size=rows_per_group)
    return Path(root)


def ramp_rows(n_records: int, n_samples: int, splits=("train",)) -> list[dict]:
    """Records whose samples read record_number * 1e5 + sample_index (exact in float32)."""
    rows = []
    for i in range(n_records):
        value = i * 100_000 + np.arange(n_samples, dtype=np.float64)
        rows.append(synthetic_row(f"run{i}/clean", splits[i % len(splits)], CLASSES[i % 4],
                                  {"acc_bR1_y": value, "acc_c_x": -value}))
    return rows


def stream(dataset, **loader_args) -> list[tuple[np.ndarray, int, int]]:
    items = DataLoader(dataset, batch_size=None, **loader_args) if loader_args else dataset
    return [(w.numpy(), int(y), int(i)) for w, y, i in items]


def test_windows_never_cross_records(tmp_path):
    root = write_records(tmp_path, ramp_rows(5, 1000))
    X, y, meta = load_windows(root, "train", channels=["acc_bR1_y"], length=256, overlap=100)
    assert X.shape[1:] == (1, 256) and X.dtype == np.float32
    per_record = len(range(0, 1000 - 256 + 1, 156))
    assert len(X) == 5 * per_record
    for window, label, (_, row) in zip(X[:, 0], y, meta.iterrows()):
        record = int(row["record_id"][3:].split("/")[0])
        assert np.all(window // 100_000 == record)
        np.testing.assert_array_equal(window % 100_000, row["window_start"] + np.arange(256))
        assert CLASSES[label] == row["fault_type"]
    assert set(meta["record_index"]) == set(range(5))


def test_shards_of_another_tool_may_order_their_columns_freely_but_not_change_them(tmp_path):
    root = write_records(tmp_path, ramp_rows(4, 600), n_shards=2)
    second = root / "records" / "part-00001.parquet"
    table = pq.read_table(second)
    pq.write_table(table.select(table.schema.names[::-1]), second)      # reordered: the same
    X, _, _ = load_windows(root, "train", channels=["acc_bR1_y"], length=256)
    assert len(X) == 4 * 2
    pq.write_table(table.drop(["noise_seed"]), second)                  # a column fewer
    with pytest.raises(DatasetError, match="part-00001.parquet: its columns differ"):
        load_windows(root, "train", channels=["acc_bR1_y"], length=256)


def test_split_filtering(tmp_path):
    root = write_records(tmp_path, ramp_rows(6, 600, splits=("train", "val", "test")))
    _, _, val = load_windows(root, "val", length=200)
    assert sorted(val["record_id"].unique()) == ["run1/clean", "run4/clean"]
    assert set(val["split"]) == {"val"}
    _, _, both = load_windows(root, ["train", "test"], length=200)
    assert set(both["split"]) == {"train", "test"} and both["record_id"].nunique() == 4
    assert load_windows(root, None, length=200)[2]["record_id"].nunique() == 6
    assert WindowDataset(root, "test", length=200).n_records == 2
    with pytest.raises(DatasetError, match="split 'validation'"):
        load_windows(root, "validation")


def test_streaming_matches_load_windows(tmp_path):
    root = write_records(tmp_path, ramp_rows(7, 900, splits=("train", "val")),
                         rows_per_group=2, n_shards=2)
    options = dict(channels=["acc_c_x", "acc_bR1_y"], length=128, overlap=28,
                   normalization="record")
    X, y, meta = load_windows(root, "train", records_per_batch=1, **options)
    plain = stream(WindowDataset(root, "train", records_per_batch=1, **options))
    assert len(plain) == len(X)
    for (w, label, index), x, yy, ri in zip(plain, X, y, meta["record_index"]):
        np.testing.assert_array_equal(w, x)
        assert (label, index) == (yy, ri)

    def key(items):
        return sorted((i, w.tobytes()) for w, _, i in items)

    dataset = WindowDataset(root, "train", shuffle=True, buffer_size=5, seed=3, **options)
    first = stream(dataset)
    assert key(first) == key(plain)
    assert [i for _, _, i in first] != [i for _, _, i in plain]
    assert [w.tobytes() for w, _, _ in stream(dataset)] == [w.tobytes() for w, _, _ in first]
    dataset.set_epoch(1)
    assert [w.tobytes() for w, _, _ in stream(dataset)] != [w.tobytes() for w, _, _ in first]
    assert key(stream(dataset, num_workers=2)) == key(plain)


def test_blocks_of_whole_records_add_up_to_load_windows(tmp_path):
    root = write_records(tmp_path, ramp_rows(7, 900), rows_per_group=2, n_shards=2)
    options = dict(channels=["acc_c_x", "acc_bR1_y"], length=128, overlap=28)
    X, y, meta = load_windows(root, "train", **options)
    blocks = list(window_blocks(root, "train", block_samples=2 * 128 * 20, **options))
    assert len(blocks) > 2                      # 8 windows a record, about 20 a block
    for bX, _, bmeta in blocks[:-1]:
        assert 20 <= len(bX) < 28 and bmeta["record_index"].nunique() * 8 == len(bX)
    np.testing.assert_array_equal(np.concatenate([b[0] for b in blocks]), X)
    np.testing.assert_array_equal(np.concatenate([b[1] for b in blocks]), y)
    pd.testing.assert_frame_equal(pd.concat([b[2] for b in blocks], ignore_index=True), meta)
    with pytest.raises(DatasetError, match="holds a window of 1000 samples"):
        next(window_blocks(root, "train", length=1000))


def test_worker_sharding_by_record_when_one_row_group(tmp_path):
    root = write_records(tmp_path, ramp_rows(5, 500))
    dataset = WindowDataset(root, "train", length=100)
    batches = list(DataLoader(dataset, batch_size=4, num_workers=2))
    windows, labels, index = (torch.cat(parts) for parts in zip(*batches))
    assert windows.shape[1:] == (1, 100) and labels.dtype == torch.int64
    X, y, meta = load_windows(root, "train", length=100)
    assert sorted(index.tolist()) == sorted(meta["record_index"].tolist())
    assert sorted(windows[:, 0, 0].tolist()) == sorted(X[:, 0, 0].tolist())


def test_channel_selection_on_simulated_records(tmp_path):
    rows = [simulated_row("a/clean", "test", "inner"), simulated_row("b/clean", "test", "none")]
    root = write_records(tmp_path, rows)
    X, y, meta = load_windows(root, "test", length=1024)
    assert X.shape == (10, 1, 1024)
    np.testing.assert_allclose(X[0, 0], rows[0]["acc_bR1_y"][:1024], rtol=1e-6)
    assert list(y) == [1] * 5 + [0] * 5
    X2, _, _ = load_windows(root, "test", channels=["acc_c_x", "acc_bL1_y"], length=1024)
    np.testing.assert_allclose(X2[6, 0], rows[1]["acc_c_x"][1024:2048], rtol=1e-6)
    np.testing.assert_allclose(X2[6, 1], rows[1]["acc_bL1_y"][1024:2048], rtol=1e-6)
    for column in ("snr_db", "hp_speed_hz", "fault_width_mm", "bpfi_order", "run_id"):
        assert column in meta
    with pytest.raises(DatasetError, match="channel 'acc_DE'"):
        load_windows(root, "test", channels=["acc_DE"])


def test_default_channel_for_measured_data(tmp_path):
    x = np.arange(3000.0)
    root = write_records(tmp_path, [synthetic_row("m/clean", "test", "inner",
                                                  {"acc_FE": -x, "acc_DE": x}, fs=12000.0)])
    X, _, _ = load_windows(root, "test", length=1000)
    np.testing.assert_array_equal(X[1, 0], x[1000:2000])


def test_resampling_changes_length_by_the_ratio(tmp_path):
    fs, n = 25600.0, 6400
    t = np.arange(n) / fs
    sine = np.sin(2 * np.pi * 1000.0 * t)
    out = resample(sine, fs, 12000.0)
    assert len(out) == math.ceil(n * 15 / 32)
    spectrum = np.abs(np.fft.rfft(out[200:-200] * np.hanning(len(out) - 400)))
    freqs = np.fft.rfftfreq(len(out) - 400, 1 / 12000.0)
    assert abs(freqs[np.argmax(spectrum)] - 1000.0) < 12000.0 / (len(out) - 400)
    assert len(resample(sine, 12000.0, 48000.0)) == 4 * n
    with pytest.raises(DatasetError, match="cannot resample"):
        resample(sine, 25600.0, 12000.0 * math.pi)

    root = write_records(tmp_path, [synthetic_row("s/clean", "test", "normal", {"acc_bR1_y": sine})])
    X, _, meta = load_windows(root, "test", length=500, target_fs=12000.0)
    assert len(X) == math.ceil(n * 15 / 32) // 500
    assert set(meta["fs"]) == {12000.0} and set(meta["source_fs"]) == {fs}


def test_order_tracking_puts_an_order_on_one_bin_at_every_speed(tmp_path):
    """A line at 7.3 orders of the HP shaft, recorded at two speeds, falls on the same
    bin of the order-tracked windows (256 samples per revolution, 2048-sample windows
    of 8 revolutions: 1/8 order per bin); the windows' rate is 256 x speed."""
    fs, rows = 25600.0, []
    for k, shaft_hz in enumerate((23.7, 51.3)):
        t = np.arange(int(fs)) / fs
        line = np.sin(2 * np.pi * 7.3 * shaft_hz * t)
        rows.append(synthetic_row(f"r{k}/clean", "test", "normal", {"acc_bR1_y": line},
                                  shaft_hz=shaft_hz))
    root = write_records(tmp_path, rows)
    X, _, meta = load_windows(root, "test", length=2048, samples_per_rev=256.0)
    peaks = set()
    for speed, group in meta.groupby("hp_speed_hz"):
        rate = group["fs"].iloc[0]
        assert rate == order_rate(fs, speed, 256.0)
        assert abs(rate / (256.0 * speed) - 1) < 1e-5
        assert len(group) == math.ceil(rate) // 2048     # 1 s records
        spectrum = np.abs(np.fft.rfft(X[group.index[0], 0] * np.hanning(2048)))
        peaks.add(int(np.argmax(spectrum)))
    assert peaks == {round(7.3 * 8)}
    with pytest.raises(DatasetError, match="positive shaft speed"):
        order_rate(fs, float("nan"), 256.0)
    with pytest.raises(DatasetError, match="too far below fs"):
        order_rate(48000.0, 3.3, 4.0)          # 13.2 Hz: no fraction q <= 1000 near it
    with pytest.raises(DatasetError, match="not both"):
        WindowSpec(target_fs=12000.0, samples_per_rev=256.0)


@pytest.mark.parametrize("fs, target_fs, samples_per_rev, speed_hz", [
    (25600.0, None, None, 30.0), (25600.0, 12000.0, None, 30.0), (12000.0, 48000.0, None, 30.0),
    (25600.0, None, 256.0, 23.7),
    # 261 x 49.06 Hz over 0.5 s is 6402.2 samples nominally; the rounded rate gives 6400
    (25600.0, None, 261.0, 49.06353373539049)])
def test_resampled_length_is_the_length_a_record_is_cut_from(fs, target_fs, samples_per_rev,
                                                              speed_hz):
    """What a method that sizes its window to the shortest record is told (the
    record's length at the windows' rate) is the length it is cut from."""
    n = int(fs / 2)
    rate = window_rate(fs, target_fs, samples_per_rev, speed_hz)
    spec = WindowSpec(length=resampled_length(n, fs, rate), target_fs=target_fs,
                      samples_per_rev=samples_per_rev)
    windows, starts, out_fs = record_windows(np.zeros((1, n)), fs, spec, speed_hz)
    assert out_fs == rate and len(windows) == 1
    assert len(record_windows(np.zeros((1, n - 4)), fs, spec, speed_hz)[0]) == 0


def test_highpass_drops_the_shaft_lines_and_keeps_the_band_above():
    fs = 25600.0
    t = np.arange(int(fs)) / fs
    signal = np.stack([10 * np.sin(2 * np.pi * 30 * t) + np.sin(2 * np.pi * 3000 * t)])
    windows, _, _ = record_windows(signal, fs, WindowSpec(length=2048, highpass_hz=500.0))
    middle = windows[len(windows) // 2, 0]          # away from the record's ends
    assert middle.std() == pytest.approx(1 / math.sqrt(2), rel=0.02)
    spectrum = np.abs(np.fft.rfft(middle * np.hanning(2048)))
    assert np.fft.rfftfreq(2048, 1 / fs)[np.argmax(spectrum)] == pytest.approx(3000, abs=12.5)
    with pytest.raises(DatasetError, match="fs/2"):
        record_windows(signal, 1000.0, WindowSpec(length=100, highpass_hz=500.0))


def test_normalizations():
    rng = np.random.default_rng(0)
    signal = np.stack([3.0 + 2.0 * rng.standard_normal(4000), np.linspace(0, 10, 4000)])
    windows, starts, _ = record_windows(signal, 1000.0, WindowSpec(length=1000, normalization="window"))
    np.testing.assert_allclose(windows.mean(axis=-1), 0.0, atol=1e-5)
    np.testing.assert_allclose(windows.std(axis=-1), 1.0, atol=1e-5)
    windows, _, _ = record_windows(signal, 1000.0, WindowSpec(length=1000, normalization="record"))
    whole = windows.transpose(1, 0, 2).reshape(2, -1)
    np.testing.assert_allclose(whole.mean(axis=-1), 0.0, atol=1e-5)
    np.testing.assert_allclose(whole.std(axis=-1), 1.0, atol=1e-5)
    assert abs(windows[0, 1].mean()) > 1.0
    raw, _, _ = record_windows(signal, 1000.0, WindowSpec(length=1000))
    np.testing.assert_allclose(raw[2], signal[:, 2000:3000].astype(np.float32))
    constant, _, _ = record_windows(np.ones((1, 300)), 1.0, WindowSpec(length=100, normalization="window"))
    assert np.all(constant == 0)
    assert record_windows(signal, 1000.0, WindowSpec(length=5000))[0].shape == (0, 2, 5000)


def test_window_spec_rejects_bad_values():
    for bad in (dict(length=1), dict(length=100, overlap=100), dict(overlap=-1),
                dict(normalization="zscore"), dict(target_fs=0.0), dict(samples_per_rev=2.0),
                dict(highpass_hz=-5.0),
                dict(channels=["bR1_y"]),
                dict(channels=["acc_c_x", "acc_c_x"])):
        with pytest.raises(DatasetError):
            WindowSpec(**bad)


def test_labels_and_bad_datasets(tmp_path):
    assert encode_labels(["normal", "rolling_element", "inner", "outer"]).tolist() == [0, 3, 1, 2]
    with pytest.raises(DatasetError, match="fault_type 'ball'"):
        encode_labels(["ball"])
    with pytest.raises(DatasetError, match="not a dataset"):
        load_windows(tmp_path / "nowhere", "test")
    bad = tmp_path / "bad"
    (bad / "records").mkdir(parents=True)
    (bad / "records" / "part-00000.parquet").write_bytes(b"not parquet at all")
    with pytest.raises(DatasetError, match="part-00000.parquet: cannot read"):
        load_windows(bad, "test")
    short = write_records(tmp_path / "short", ramp_rows(2, 100))
    with pytest.raises(DatasetError, match="holds a window of 2048 samples"):
        load_windows(short, "train")
    with pytest.raises(DatasetError, match="no records in split val"):
        load_windows(short, "val")
    table = pq.read_table(short / "records" / "part-00000.parquet").drop_columns(["fault_type"])
    pq.write_table(table, short / "records" / "part-00000.parquet")
    with pytest.raises(DatasetError, match="missing column.*fault_type"):
        load_windows(short, "train", length=50)


def test_record_table_follows_record_index(tmp_path):
    root = write_records(tmp_path, ramp_rows(5, 300, splits=("train", "val")), rows_per_group=1,
                         n_shards=2)
    table = record_table(root, "train")
    assert table["record_index"].tolist() == [0, 1, 2]
    assert table["record_id"].tolist() == ["run0/clean", "run2/clean", "run4/clean"]
    assert not any(c.startswith("acc_") for c in table.columns)
    _, _, meta = load_windows(root, "train", length=100)
    firsts = meta.groupby("record_index")["record_id"].first()
    assert firsts.tolist() == table["record_id"].tolist()


def test_reads_what_the_dataset_writer_writes(tmp_path):
    dataset = pytest.importorskip("datagen.dataset")
    rows = [simulated_row("r1/clean", "train", "inner"),
            simulated_row("r1/snr10", "train", "inner", snr_db=10.0, seed=3),
            simulated_row("r2/clean", "test", "ball")]
    root = dataset.write_records(tmp_path / "ds", rows, {})
    X, y, meta = load_windows(root, "train", length=1024)
    assert X.shape == (10, 1, 1024) and set(y) == {CLASSES.index("inner")}
    assert meta.groupby("record_id")["snr_db"].first().to_dict() == {"r1/clean": math.inf,
                                                                     "r1/snr10": 10.0}
    np.testing.assert_array_equal(X[5, 0], np.asarray(rows[1]["acc_bR1_y"][:1024], np.float32))
    _, y_test, _ = load_windows(root, "test", length=1024)
    assert set(y_test) == {CLASSES.index("rolling_element")}
